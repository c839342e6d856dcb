//! Laboratory tests on bonded specimens (DESIGN §4.5): the Brazilian (indirect tensile) test.
//! They are machines of `bpm run` and the building blocks of the bond calibration.

pub mod brazilian;

pub use brazilian::{Brazilian, BrazilianCfg};
