//! Helium II properties by temperature, the entropy of the paper's Eq. (3), and Feynman's rule.

pub mod helium;
