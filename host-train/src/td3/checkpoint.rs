//! Checkpoints: the complete state of a [`Td3`], so that training N steps, saving, loading and
//! training M more gives the same bits as training N + M steps straight.
//!
//! Format `VEERTD3C` version 1, all little-endian:
//!
//! | field | encoding |
//! |---|---|
//! | magic | 8 bytes `VEERTD3C` |
//! | version | u32 = 1 |
//! | total length | u64, bytes of the whole file including this header and the CRC |
//! | observation width | u32 |
//! | hyperparameters | every field of [`Hyperparameters`] in declaration order: f64 for reals, u64 for counts (u32 for `updates_per_step`) |
//! | counters | environment steps u64, critic updates u64 |
//! | RNG acting, learning | each: ChaCha8 seed (32 bytes), stream u64, word position u128 |
//! | actor θ, target θ′ | each a vector: length u64, then f32 values |
//! | actor Adam | steps u64, m vector, v vector |
//! | critics ω₁ω₂, targets | two vectors |
//! | critic Adam | steps u64, m vector, v vector |
//! | replay | length u64, cursor u64, rows vector (length · (2·obs + 4) f32) |
//! | CRC-32 | u32 (IEEE, as zlib) of every byte before it |
//!
//! Parameter vectors are the flat internal layout ([`super::mlp`]), padding included. Loading
//! checks the magic, the version, the length, the checksum, the hyperparameters' domains and
//! that every part has the size the shapes imply, and returns a [`Td3Error`] for each failure;
//! no input makes it panic or allocate more than the file's size. The instruction set is not
//! stored: a checkpoint resumes on whatever [`Isa::detect`] finds (bit-identical continuation
//! needs the same one).

use super::adam::{Adam, AdamConfig};
use super::kernels::Isa;
use super::replay::Replay;
use super::{Hyperparameters, Td3, Td3Error, Work};
use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::io::{Read, Write};

/// Checkpoint magic.
pub const MAGIC: [u8; 8] = *b"VEERTD3C";
/// Checkpoint format version.
pub const VERSION: u32 = 1;
/// Bytes before the body: magic, version, total length.
const HEAD: usize = 8 + 4 + 8;

/// A byte sink that also sums the CRC.
struct Sink<'a, W: Write> {
    w: &'a mut W,
    crc: crc32fast::Hasher,
    buf: Vec<u8>,
}

impl<W: Write> Sink<'_, W> {
    fn bytes(&mut self, b: &[u8]) -> std::io::Result<()> {
        self.crc.update(b);
        self.buf.extend_from_slice(b);
        if self.buf.len() >= 1 << 16 {
            self.w.write_all(&self.buf)?;
            self.buf.clear();
        }
        Ok(())
    }
    fn u32(&mut self, x: u32) -> std::io::Result<()> {
        self.bytes(&x.to_le_bytes())
    }
    fn u64(&mut self, x: u64) -> std::io::Result<()> {
        self.bytes(&x.to_le_bytes())
    }
    fn f64(&mut self, x: f64) -> std::io::Result<()> {
        self.bytes(&x.to_le_bytes())
    }
    fn f32s(&mut self, v: &[f32]) -> std::io::Result<()> {
        self.u64(v.len() as u64)?;
        for x in v {
            self.bytes(&x.to_le_bytes())?;
        }
        Ok(())
    }
    fn rng(&mut self, r: &ChaCha8Rng) -> std::io::Result<()> {
        self.bytes(&r.get_seed())?;
        self.u64(r.get_stream())?;
        self.bytes(&r.get_word_pos().to_le_bytes())
    }
    fn finish(mut self) -> std::io::Result<()> {
        let crc = self.crc.clone().finalize();
        self.buf.extend_from_slice(&crc.to_le_bytes());
        self.w.write_all(&self.buf)?;
        self.w.flush()
    }
}

/// A cursor over a checked byte slice; every read past the end is [`Td3Error::Truncated`].
struct Source<'a> {
    b: &'a [u8],
}

impl<'a> Source<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], Td3Error> {
        if n > self.b.len() {
            return Err(Td3Error::Truncated);
        }
        let (head, rest) = self.b.split_at(n);
        self.b = rest;
        Ok(head)
    }
    fn array<const N: usize>(&mut self) -> Result<[u8; N], Td3Error> {
        let mut a = [0u8; N];
        a.copy_from_slice(self.take(N)?);
        Ok(a)
    }
    fn u32(&mut self) -> Result<u32, Td3Error> {
        Ok(u32::from_le_bytes(self.array()?))
    }
    fn u64(&mut self) -> Result<u64, Td3Error> {
        Ok(u64::from_le_bytes(self.array()?))
    }
    fn usize(&mut self) -> Result<usize, Td3Error> {
        usize::try_from(self.u64()?).map_err(|_| Td3Error::Corrupt("count out of range"))
    }
    fn f64(&mut self) -> Result<f64, Td3Error> {
        Ok(f64::from_le_bytes(self.array()?))
    }
    /// A length-prefixed f32 vector that must hold exactly `expect` values.
    fn f32s(&mut self, expect: usize, what: &'static str) -> Result<Vec<f32>, Td3Error> {
        let n = self.usize()?;
        if n != expect {
            return Err(Td3Error::Corrupt(what));
        }
        let bytes = self.take(n.checked_mul(4).ok_or(Td3Error::Truncated)?)?;
        Ok(bytes
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect())
    }
    fn rng(&mut self) -> Result<ChaCha8Rng, Td3Error> {
        let seed: [u8; 32] = self.array()?;
        let stream = self.u64()?;
        let pos = u128::from_le_bytes(self.array()?);
        let mut r = ChaCha8Rng::from_seed(seed);
        r.set_stream(stream);
        r.set_word_pos(pos);
        Ok(r)
    }
}

fn write_hp<W: Write>(s: &mut Sink<'_, W>, hp: &Hyperparameters) -> std::io::Result<()> {
    s.f64(hp.gamma)?;
    s.u64(hp.batch_size as u64)?;
    s.u64(hp.replay_size as u64)?;
    s.f64(hp.lr_actor)?;
    s.f64(hp.lr_critic)?;
    s.f64(hp.tau)?;
    s.f64(hp.adam_beta1)?;
    s.f64(hp.adam_beta2)?;
    s.f64(hp.adam_eps)?;
    s.f64(hp.target_noise)?;
    s.f64(hp.target_noise_clip)?;
    s.u64(hp.hidden_layers as u64)?;
    s.u64(hp.hidden_neurons as u64)?;
    s.u64(hp.policy_delay)?;
    s.f64(hp.exploration_noise)?;
    s.u64(hp.warmup_steps)?;
    s.u32(hp.updates_per_step)
}

fn read_hp(s: &mut Source<'_>) -> Result<Hyperparameters, Td3Error> {
    Ok(Hyperparameters {
        gamma: s.f64()?,
        batch_size: s.usize()?,
        replay_size: s.usize()?,
        lr_actor: s.f64()?,
        lr_critic: s.f64()?,
        tau: s.f64()?,
        adam_beta1: s.f64()?,
        adam_beta2: s.f64()?,
        adam_eps: s.f64()?,
        target_noise: s.f64()?,
        target_noise_clip: s.f64()?,
        hidden_layers: s.usize()?,
        hidden_neurons: s.usize()?,
        policy_delay: s.u64()?,
        exploration_noise: s.f64()?,
        warmup_steps: s.u64()?,
        updates_per_step: s.u32()?,
    })
}

impl Td3 {
    /// Bytes [`Td3::save`] writes.
    pub fn checkpoint_len(&self) -> usize {
        let vec = |n: usize| 8 + 4 * n;
        let rng = 32 + 8 + 16;
        let hp = 16 * 8 + 4;
        let (al, cl) = (self.actor_p.len(), self.critic_p.len());
        HEAD + 4
            + hp
            + 16
            + 2 * rng
            + 4 * vec(al)
            + 8
            + 4 * vec(cl)
            + 8
            + 16
            + vec(self.replay.raw().len())
            + 4
    }

    /// Writes the complete state (format in the module docs).
    pub fn save(&self, w: &mut impl Write) -> Result<(), Td3Error> {
        let mut s = Sink {
            w,
            crc: crc32fast::Hasher::new(),
            buf: Vec::with_capacity(1 << 16),
        };
        s.bytes(&MAGIC)?;
        s.u32(VERSION)?;
        s.u64(self.checkpoint_len() as u64)?;
        s.u32(self.obs_dim as u32)?;
        write_hp(&mut s, &self.hp)?;
        s.u64(self.steps)?;
        s.u64(self.updates)?;
        s.rng(&self.rng_act)?;
        s.rng(&self.rng_learn)?;
        s.f32s(&self.actor_p)?;
        s.f32s(&self.actor_t)?;
        s.u64(self.actor_opt.t)?;
        s.f32s(&self.actor_opt.m)?;
        s.f32s(&self.actor_opt.v)?;
        s.f32s(&self.critic_p)?;
        s.f32s(&self.critic_t)?;
        s.u64(self.critic_opt.t)?;
        s.f32s(&self.critic_opt.m)?;
        s.f32s(&self.critic_opt.v)?;
        s.u64(self.replay.len() as u64)?;
        s.u64(self.replay.cursor() as u64)?;
        s.f32s(self.replay.raw())?;
        s.finish()?;
        Ok(())
    }

    /// Restores a state written by [`Td3::save`].
    pub fn load(r: &mut impl Read) -> Result<Td3, Td3Error> {
        let mut bytes = Vec::new();
        r.read_to_end(&mut bytes)?;
        Self::from_checkpoint(&bytes)
    }

    /// Restores a state from checkpoint bytes.
    pub fn from_checkpoint(bytes: &[u8]) -> Result<Td3, Td3Error> {
        let mut head = Source { b: bytes };
        if head.take(8).ok() != Some(&MAGIC[..]) {
            return Err(if bytes.len() < 8 {
                Td3Error::Truncated
            } else {
                Td3Error::BadMagic
            });
        }
        let version = head.u32()?;
        if version != VERSION {
            return Err(Td3Error::UnsupportedVersion(version));
        }
        let total = head.u64()?;
        if (bytes.len() as u64) < total {
            return Err(Td3Error::Truncated);
        }
        if (bytes.len() as u64) > total || total < (HEAD + 4) as u64 {
            return Err(Td3Error::Corrupt("length"));
        }
        let (body, crc) = bytes.split_at(bytes.len() - 4);
        let stored = u32::from_le_bytes([crc[0], crc[1], crc[2], crc[3]]);
        // Fuzzing builds skip the checksum so that mutated inputs reach the checks behind it.
        if crc32fast::hash(body) != stored && !cfg!(fuzzing) {
            return Err(Td3Error::Checksum);
        }
        let mut s = Source { b: &body[HEAD..] };
        let obs_dim = s.u32()? as usize;
        let hp = read_hp(&mut s)?;
        hp.validate()?;
        if obs_dim == 0 || obs_dim > super::MAX_WIDTH {
            return Err(Td3Error::Corrupt("observation width"));
        }
        let (actor, critic) = Td3::shapes(obs_dim, &hp);
        let (al, cl) = (actor.param_len(), 2 * critic.param_len());
        let steps = s.u64()?;
        let updates = s.u64()?;
        let rng_act = s.rng()?;
        let rng_learn = s.rng()?;
        let adam = |lr| AdamConfig {
            lr,
            beta1: hp.adam_beta1,
            beta2: hp.adam_beta2,
            eps: hp.adam_eps,
        };
        let actor_p = s.f32s(al, "actor parameters")?;
        let actor_t = s.f32s(al, "actor target")?;
        let actor_opt = Adam {
            config: adam(hp.lr_actor),
            t: s.u64()?,
            m: s.f32s(al, "actor Adam m")?,
            v: s.f32s(al, "actor Adam v")?,
        };
        let critic_p = s.f32s(cl, "critic parameters")?;
        let critic_t = s.f32s(cl, "critic targets")?;
        let critic_opt = Adam {
            config: adam(hp.lr_critic),
            t: s.u64()?,
            m: s.f32s(cl, "critic Adam m")?,
            v: s.f32s(cl, "critic Adam v")?,
        };
        let len = s.usize()?;
        let cursor = s.usize()?;
        let row = 2 * obs_dim + super::ACTION_DIM + 2;
        if len > hp.replay_size {
            return Err(Td3Error::Corrupt("replay length"));
        }
        let data = s.f32s(len * row, "replay rows")?;
        let replay = Replay::from_raw(obs_dim, hp.replay_size, len, cursor, data)
            .ok_or(Td3Error::Corrupt("replay cursor"))?;
        if !s.b.is_empty() {
            return Err(Td3Error::Corrupt("trailing bytes"));
        }
        // The counters as training makes them (found by fuzzing: a crafted `updates` of 2⁶⁴ − 1
        // overflowed the next update): each bounded far beyond any run, one critic Adam step
        // per update, one actor step per `policy_delay` updates.
        const MAX_COUNT: u64 = 1 << 48;
        if steps > MAX_COUNT || updates > MAX_COUNT {
            return Err(Td3Error::Corrupt("step counters"));
        }
        if critic_opt.t != updates || actor_opt.t != updates / hp.policy_delay {
            return Err(Td3Error::Corrupt("optimizer step counts"));
        }
        Ok(Td3 {
            obs_dim,
            isa: Isa::detect(),
            work: Work::new(&actor, &critic, obs_dim, hp.batch_size),
            actor,
            critic,
            actor_p,
            actor_t,
            actor_opt,
            critic_p,
            critic_t,
            critic_opt,
            replay,
            rng_act,
            rng_learn,
            steps,
            updates,
            hp,
            qat: None,
            pair: None,
        })
    }
}
