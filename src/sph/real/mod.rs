//! The floating-point type a solver runs in (`--precision f32|f64`), and its SIMD vectors
//! ([`vector`], for the passes' lanes).

use std::fmt::Debug;
use std::iter::Sum;
use std::ops::{AddAssign, SubAssign};

#[cfg(target_arch = "x86_64")]
pub mod vector;

/// A floating-point scalar the CPU solver is generic over.
pub trait Real:
    num_traits::Float + Send + Sync + Debug + Default + AddAssign + SubAssign + Sum + 'static
{
    /// Name used in manifests and error messages.
    const NAME: &'static str;
    /// Converts from f64 (rounding for f32).
    fn c(x: f64) -> Self;
    /// Widens to f64.
    fn f64(self) -> f64;
    /// Raw bits widened to u64, for state hashes.
    fn bits(self) -> u64;
    /// Bytes of one value in a checkpoint.
    const BYTES: usize;
    /// Appends the little-endian bytes (bit-exact).
    fn put_le(self, out: &mut Vec<u8>);
    /// Reads a value from `BYTES` little-endian bytes.
    fn get_le(b: &[u8]) -> Self;
    /// The slice as f64s, when this is f64 (for the list build's wide scan).
    fn as_f64s(s: &[Self]) -> Option<&[f64]>;
    /// The slice as f32s, when this is f32 (for the list build's wide scan).
    fn as_f32s(s: &[Self]) -> Option<&[f32]>;
    /// The passes' SIMD lanes of this precision (`passes::lanes`).
    #[cfg(target_arch = "x86_64")]
    type Lane: vector::Lane<E = Self>;
}

impl Real for f64 {
    const NAME: &'static str = "f64";
    #[inline(always)]
    fn c(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn f64(self) -> f64 {
        self
    }
    fn bits(self) -> u64 {
        self.to_bits()
    }
    const BYTES: usize = 8;
    fn put_le(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
    fn get_le(b: &[u8]) -> Self {
        let mut a = [0u8; 8];
        a.copy_from_slice(&b[..8]);
        f64::from_le_bytes(a)
    }
    #[cfg(target_arch = "x86_64")]
    type Lane = vector::F64x4;
    fn as_f64s(s: &[Self]) -> Option<&[f64]> {
        Some(s)
    }
    fn as_f32s(_: &[Self]) -> Option<&[f32]> {
        None
    }
}

impl Real for f32 {
    const NAME: &'static str = "f32";
    #[inline(always)]
    fn c(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn f64(self) -> f64 {
        self as f64
    }
    fn bits(self) -> u64 {
        self.to_bits() as u64
    }
    const BYTES: usize = 4;
    fn put_le(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
    fn get_le(b: &[u8]) -> Self {
        let mut a = [0u8; 4];
        a.copy_from_slice(&b[..4]);
        f32::from_le_bytes(a)
    }
    #[cfg(target_arch = "x86_64")]
    type Lane = vector::F32x8;
    fn as_f64s(_: &[Self]) -> Option<&[f64]> {
        None
    }
    fn as_f32s(s: &[Self]) -> Option<&[f32]> {
        Some(s)
    }
}
