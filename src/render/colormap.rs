//! The RGBA8 words the shader reads and writes; the colours themselves are `crate::colour`'s.

/// Packs RGB into the little-endian RGBA8 word the shader writes.
pub fn pack([r, g, b]: [u8; 3]) -> u32 {
    r as u32 | (g as u32) << 8 | (b as u32) << 16 | 0xFF00_0000
}

pub fn unpack(c: u32) -> [u8; 3] {
    [c as u8, (c >> 8) as u8, (c >> 16) as u8]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::count::image::rgb_to_grey;
    use crate::colour::{NORMAL, SUPERFLUID, WALL};

    #[test]
    fn species_grey_levels_separate_normal_fluid() {
        let g = |c: [u8; 3]| rgb_to_grey(c[0], c[1], c[2]);
        assert!(g(NORMAL) > 150 && g(SUPERFLUID) < 100 && g(WALL) < 100);
    }

    #[test]
    fn words_round_trip() {
        assert_eq!(unpack(pack([1, 2, 3])), [1, 2, 3]);
    }
}
