//! Shared by the targets: reading floats, states and obstacles out of the fuzzer's bytes.

use veer_core::obstacle::Obstacle;
use veer_core::state::State;

/// A cursor over the fuzzer's bytes; past the end it yields zeros.
pub struct Bytes<'a>(pub &'a [u8]);

impl Bytes<'_> {
    /// The next byte.
    pub fn u8(&mut self) -> u8 {
        let (b, rest) = self.0.split_first().map_or((0, &[][..]), |(b, r)| (*b, r));
        self.0 = rest;
        b
    }

    /// The next 4 bytes as an f32: any bit pattern, NaN and infinities included.
    pub fn f32(&mut self) -> f32 {
        f32::from_le_bytes([self.u8(), self.u8(), self.u8(), self.u8()])
    }
}

impl Bytes<'_> {
    /// A state of any six f32 bit patterns.
    pub fn state(&mut self) -> State {
        State::new(
            self.f32(),
            self.f32(),
            self.f32(),
            self.f32(),
            self.f32(),
            self.f32(),
        )
    }

    /// 0 to `max` obstacles of any f32 bit patterns (the count from one byte).
    pub fn obstacles(&mut self, max: u8) -> Vec<Obstacle> {
        let n = usize::from(self.u8() % (max + 1));
        (0..n)
            .map(|_| Obstacle {
                x: self.f32(),
                y: self.f32(),
                psi: self.f32(),
                speed: self.f32(),
            })
            .collect()
    }
}
