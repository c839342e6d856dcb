//! Laboratory tests on bonded specimens (DESIGN §4.5): the Brazilian (indirect tensile) test
//! and the uniaxial compression (UCS) test. They are machines of `bpm run` and the building
//! blocks of the bond calibration (`bpm calibrate`).

pub mod brazilian;
pub mod loading;
pub mod ucs;

pub use brazilian::{Brazilian, BrazilianCfg};
pub use ucs::{Ucs, UcsCfg};
