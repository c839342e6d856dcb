//! The contact laws' scenario tables: each `[[interaction]]` variant *is* its law's parameter
//! struct (the `model` key picks it), with the checks of its own keys and the law it builds for
//! a pair of materials. Adding a law is its file, its struct here and one variant of
//! [`crate::config::schema::Interaction`] (the registry).
//!
//! Checks return `(key, message)` so that this module needs nothing of the scenario loader;
//! the loader prefixes the key with the table (`interaction[2].restitution`).

use super::{ContactModel, LinearSpringDashpot};
use crate::material::Material;
use serde::{Deserialize, Serialize};

/// What every law's table provides.
pub trait LawParams {
    /// The two materials the law joins.
    fn materials(&self) -> &[String; 2];
    /// The law's own keys; `Err((key, message))` names the first bad one.
    fn check(&self) -> Result<(), (&'static str, String)>;
    /// The law between materials `a` and `b` (the table's two, in its order).
    fn law(&self, a: &Material, b: &Material) -> ContactModel;
}

/// The keys every law shares: restitution in (0, 1], friction and rolling friction ≥ 0.
fn check_common(restitution: f64, friction: f64, rolling_friction: f64) -> Result<(), (&'static str, String)> {
    if !(restitution > 0.0 && restitution <= 1.0) {
        return Err(("restitution", format!("must be in (0, 1] (got {restitution})")));
    }
    for (key, v) in [("friction", friction), ("rolling_friction", rolling_friction)] {
        if !(v >= 0.0 && v.is_finite()) {
            return Err((key, format!("must be ≥ 0 (got {v})")));
        }
    }
    Ok(())
}

fn positive(key: &'static str, v: f64) -> Result<(), (&'static str, String)> {
    if v > 0.0 && v.is_finite() { Ok(()) } else { Err((key, format!("must be a positive number (got {v})"))) }
}

/// `model = "hertz_mindlin"`: Hertz–Mindlin with Tsuji damping ([`super::HertzMindlin`]); the
/// stiffness comes from the materials' E and ν.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct HertzMindlinParams {
    pub materials: [String; 2],
    pub restitution: f64,
    pub friction: f64,
    #[serde(default)]
    pub rolling_friction: f64,
}

impl LawParams for HertzMindlinParams {
    fn materials(&self) -> &[String; 2] {
        &self.materials
    }
    fn check(&self) -> Result<(), (&'static str, String)> {
        check_common(self.restitution, self.friction, self.rolling_friction)
    }
    fn law(&self, a: &Material, b: &Material) -> ContactModel {
        ContactModel::hertz_mindlin(a, b, self.restitution, self.friction, self.rolling_friction)
    }
}

/// `model = "linear"`: the linear spring–dashpot ([`LinearSpringDashpot`]) with its own
/// stiffnesses, N/m.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LinearParams {
    pub materials: [String; 2],
    /// N/m
    pub normal_stiffness: f64,
    /// N/m
    pub tangential_stiffness: f64,
    pub restitution: f64,
    pub friction: f64,
    #[serde(default)]
    pub rolling_friction: f64,
}

impl LawParams for LinearParams {
    fn materials(&self) -> &[String; 2] {
        &self.materials
    }
    fn check(&self) -> Result<(), (&'static str, String)> {
        positive("normal_stiffness", self.normal_stiffness)?;
        positive("tangential_stiffness", self.tangential_stiffness)?;
        check_common(self.restitution, self.friction, self.rolling_friction)
    }
    fn law(&self, _: &Material, _: &Material) -> ContactModel {
        ContactModel::Linear(LinearSpringDashpot::new(self.normal_stiffness, self.tangential_stiffness, self.restitution, self.friction, self.rolling_friction))
    }
}

/// `model = "hysteretic"`: the Walton–Braun spring of seed 001 ([`super::WaltonBraun`]).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct HystereticParams {
    pub materials: [String; 2],
    pub restitution: f64,
    /// kk = Kτ/Knl (seed 001 eq. A4).
    pub tangential_stiffness_ratio: f64,
    pub friction: f64,
    #[serde(default)]
    pub rolling_friction: f64,
}

impl LawParams for HystereticParams {
    fn materials(&self) -> &[String; 2] {
        &self.materials
    }
    fn check(&self) -> Result<(), (&'static str, String)> {
        positive("tangential_stiffness_ratio", self.tangential_stiffness_ratio)?;
        check_common(self.restitution, self.friction, self.rolling_friction)
    }
    fn law(&self, a: &Material, b: &Material) -> ContactModel {
        ContactModel::hysteretic(a, b, self.restitution, self.tangential_stiffness_ratio, self.friction, self.rolling_friction)
    }
}
