//! The actor weights file, format `VEERACTR` version 1.
//!
//! All integers and floats little-endian. Layout:
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 8 | magic `b"VEERACTR"` |
//! | 8 | 2 | format version, u16 = 1 |
//! | 10 | 2 | number of layers L, u16 (1 ..= [`MAX_LAYERS`]) |
//! | 12 | 16 | model name, ASCII, NUL-padded (e.g. `point-mass`) |
//! | 28 | 2·(L+1) | widths n₀ (input) … n_L (output), u16 each, 1 ..= [`MAX_WIDTH`] |
//! | … | 0 or 2 | padding to a multiple of 4 |
//! | … | 4·Σ(nᵢ₋₁nᵢ + nᵢ) | per layer i: weights W (nᵢ rows × nᵢ₋₁ columns, row-major), then bias b (nᵢ), f32 |
//! | end − 4 | 4 | CRC-32 (IEEE, as zlib) of every byte before it, u32 |
//!
//! Activations are fixed by version 1: ReLU after every hidden layer, tanh after the last. A
//! reader rejects a wrong magic, another version, impossible widths, a short or long file and a
//! checksum mismatch, each with its own [`Error`].

use crate::error::Error;

/// File magic.
pub const MAGIC: [u8; 8] = *b"VEERACTR";
/// Format version this build reads and writes.
pub const VERSION: u16 = 1;
/// Most layers.
pub const MAX_LAYERS: usize = 4;
/// Widest layer (scratch buffers are this long, on the stack).
pub const MAX_WIDTH: usize = 256;
/// Bytes of the model-name field.
pub const NAME_LEN: usize = 16;

/// A parsed, checked weights file: a zero-copy view of its bytes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weights<'a> {
    widths: [u16; MAX_LAYERS + 1],
    layers: usize,
    name: [u8; NAME_LEN],
    payload: &'a [u8],
}

pub(crate) fn u16_at(b: &[u8], at: usize) -> Result<u16, Error> {
    match b.get(at..at + 2) {
        Some(&[lo, hi]) => Ok(u16::from_le_bytes([lo, hi])),
        _ => Err(Error::Truncated),
    }
}

/// The preamble every veer actor file starts with (`VEERACTR` and `VEERQACT`): `magic`, the
/// format version (u16), the layer count (u16) and the NUL-padded model name. Returns (layers,
/// name); a wrong magic, another version or a short file is its typed error.
pub(crate) fn read_preamble(
    bytes: &[u8],
    magic: &[u8; 8],
    version: u16,
) -> Result<(usize, [u8; NAME_LEN]), Error> {
    if bytes.get(..8) != Some(&magic[..]) {
        return Err(if bytes.len() < 8 {
            Error::Truncated
        } else {
            Error::BadMagic
        });
    }
    let found = u16_at(bytes, 8)?;
    if found != version {
        return Err(Error::UnsupportedVersion { found });
    }
    let layers = usize::from(u16_at(bytes, 10)?);
    let mut name = [0u8; NAME_LEN];
    name.copy_from_slice(bytes.get(12..12 + NAME_LEN).ok_or(Error::Truncated)?);
    Ok((layers, name))
}

/// Everything before the trailing CRC-32 of a file that must be exactly `total` bytes long:
/// shorter is [`Error::Truncated`], longer [`Error::BadShape`], a mismatch [`Error::Checksum`].
pub(crate) fn checked_body(bytes: &[u8], total: usize) -> Result<&[u8], Error> {
    if bytes.len() < total || total < 4 {
        return Err(Error::Truncated);
    }
    if bytes.len() > total {
        return Err(Error::BadShape);
    }
    let (body, crc) = bytes.split_at(total - 4);
    let stored = u32::from_le_bytes(crc.try_into().map_err(|_| Error::Truncated)?);
    // Fuzzing builds (`--cfg fuzzing`, set by cargo-fuzz) skip the checksum so that mutated
    // inputs reach the checks behind it; every other build checks it.
    if crc32fast::hash(body) != stored && !cfg!(fuzzing) {
        return Err(Error::Checksum);
    }
    Ok(body)
}

/// The NUL-padded model-name field as text ("" if it is not UTF-8).
pub(crate) fn name_str(name: &[u8; NAME_LEN]) -> &str {
    let end = name.iter().position(|&c| c == 0).unwrap_or(NAME_LEN);
    core::str::from_utf8(name.get(..end).unwrap_or(&[])).unwrap_or("")
}

/// Header length for `layers` layers (before the payload), padded to 4.
pub const fn header_len(layers: usize) -> usize {
    (28 + 2 * (layers + 1)).div_ceil(4) * 4
}

/// [`Error::NonFiniteWeight`] naming the first parameter that is NaN or infinite: the rule that
/// [`Weights::parse`] and [`write`] apply, and veer-train applies to weights it is about to export.
pub fn check_finite(params: impl IntoIterator<Item = f32>) -> Result<(), Error> {
    match params.into_iter().position(|p| !p.is_finite()) {
        Some(index) => Err(Error::NonFiniteWeight {
            index: u32::try_from(index).unwrap_or(u32::MAX),
        }),
        None => Ok(()),
    }
}

/// Number of f32 parameters of an MLP with these widths.
pub fn param_count(widths: &[u16]) -> usize {
    widths
        .windows(2)
        .map(|w| match w {
            [a, b] => usize::from(*a) * usize::from(*b) + usize::from(*b),
            _ => 0,
        })
        .sum()
}

impl<'a> Weights<'a> {
    /// Parses and checks a weights file.
    pub fn parse(bytes: &'a [u8]) -> Result<Self, Error> {
        let (layers, name) = read_preamble(bytes, &MAGIC, VERSION)?;
        if layers == 0 || layers > MAX_LAYERS {
            return Err(Error::BadShape);
        }
        let mut widths = [0u16; MAX_LAYERS + 1];
        for (i, w) in widths.iter_mut().take(layers + 1).enumerate() {
            *w = u16_at(bytes, 28 + 2 * i)?;
            if *w == 0 || usize::from(*w) > MAX_WIDTH {
                return Err(Error::BadShape);
            }
        }
        let head = header_len(layers);
        let payload_len = 4 * param_count(widths.get(..=layers).unwrap_or(&[]));
        let body = checked_body(bytes, head + payload_len + 4)?;
        let payload = body.get(head..).unwrap_or(&[]);
        // The one rule for every reader (the firmware, veer-sim, veer-train): an actor with a NaN
        // or infinite parameter is refused here, not run.
        check_finite(
            payload
                .chunks_exact(4)
                .map(|c| <[u8; 4]>::try_from(c).map_or(f32::NAN, f32::from_le_bytes)),
        )?;
        Ok(Weights {
            widths,
            layers,
            name,
            payload,
        })
    }

    /// Layer widths n₀ … n_L.
    pub fn widths(&self) -> &[u16] {
        self.widths.get(..=self.layers).unwrap_or(&[])
    }

    /// Number of layers L.
    pub fn layers(&self) -> usize {
        self.layers
    }

    /// The model name (`point-mass`, `robot`, `kvlcc2`, or what the exporter wrote).
    pub fn model(&self) -> &str {
        name_str(&self.name)
    }

    /// Layer `i`'s (weights, bias) as little-endian f32 bytes: nᵢ·nᵢ₋₁·4 and nᵢ·4 bytes.
    pub fn layer(&self, i: usize) -> Option<(&'a [u8], &'a [u8])> {
        let mut at = 0;
        for (l, w) in self.widths().windows(2).enumerate() {
            let (n_in, n_out) = match w {
                [a, b] => (usize::from(*a), usize::from(*b)),
                _ => return None,
            };
            let (wl, bl) = (4 * n_in * n_out, 4 * n_out);
            if l == i {
                let ws = self.payload.get(at..at + wl)?;
                let bs = self.payload.get(at + wl..at + wl + bl)?;
                return Some((ws, bs));
            }
            at += wl + bl;
        }
        None
    }
}

/// Writes a weights file into `out` (which must hold exactly [`file_len`] bytes) from layer
/// widths and the parameters in file order (per layer W row-major, then b). Returns the length.
pub fn write(model: &str, widths: &[u16], params: &[f32], out: &mut [u8]) -> Result<usize, Error> {
    let layers = widths.len().saturating_sub(1);
    if layers == 0
        || layers > MAX_LAYERS
        || widths.iter().any(|&w| w == 0 || usize::from(w) > MAX_WIDTH)
    {
        return Err(Error::BadShape);
    }
    if params.len() != param_count(widths) || model.len() > NAME_LEN {
        return Err(Error::BadShape);
    }
    check_finite(params.iter().copied())?;
    let total = file_len(widths);
    let out = out.get_mut(..total).ok_or(Error::Truncated)?;
    out.fill(0);
    let mut put = |at: usize, b: &[u8]| {
        if let Some(dst) = out.get_mut(at..at + b.len()) {
            dst.copy_from_slice(b);
        }
    };
    put(0, &MAGIC);
    put(8, &VERSION.to_le_bytes());
    put(10, &(layers as u16).to_le_bytes());
    put(12, model.as_bytes());
    for (i, w) in widths.iter().enumerate() {
        put(28 + 2 * i, &w.to_le_bytes());
    }
    let head = header_len(layers);
    for (i, p) in params.iter().enumerate() {
        put(head + 4 * i, &p.to_le_bytes());
    }
    let (body, tail) = out.split_at_mut(total - 4);
    tail.copy_from_slice(&crc32fast::hash(body).to_le_bytes());
    Ok(total)
}

/// Length of a weights file with these widths.
pub fn file_len(widths: &[u16]) -> usize {
    header_len(widths.len().saturating_sub(1)) + 4 * param_count(widths) + 4
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_non_finite_parameter_is_refused_on_write_and_on_parse() {
        let widths = [3u16, 4, 2];
        let mut params = [0.25f32; 26];
        let mut file = [0u8; 256];
        let len = file_len(&widths);
        write("point-mass", &widths, &params, &mut file[..len]).unwrap();
        assert!(Weights::parse(&file[..len]).is_ok());
        params[7] = f32::NAN;
        assert_eq!(
            write("point-mass", &widths, &params, &mut file[..len]),
            Err(Error::NonFiniteWeight { index: 7 })
        );
        // A file edited to hold an infinity, its checksum recomputed: refused by the parser,
        // which every reader (firmware, veer-sim, veer-train) goes through.
        params[7] = 0.25;
        write("point-mass", &widths, &params, &mut file[..len]).unwrap();
        let at = header_len(2) + 4 * 9;
        file[at..at + 4].copy_from_slice(&f32::INFINITY.to_le_bytes());
        let crc = crc32fast::hash(&file[..len - 4]);
        file[len - 4..len].copy_from_slice(&crc.to_le_bytes());
        assert_eq!(
            Weights::parse(&file[..len]).map(|_| ()),
            Err(Error::NonFiniteWeight { index: 9 })
        );
    }
}
