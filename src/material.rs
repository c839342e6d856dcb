//! Materials and the interaction table (one contact law and its coefficients per material pair).

use crate::contact::ContactModel;
use serde::{Deserialize, Serialize};

/// Bulk properties of a material (SI units).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Material {
    pub name: String,
    /// kg/m³
    pub density: f64,
    /// Young's modulus, Pa
    pub youngs_modulus: f64,
    /// Poisson's ratio (−)
    pub poisson_ratio: f64,
}

impl Material {
    /// Shear modulus G = E / (2(1+ν)).
    pub fn shear_modulus(&self) -> f64 {
        self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))
    }
}

/// Effective Young's modulus of two bodies, `1/E* = (1−ν1²)/E1 + (1−ν2²)/E2` (DESIGN §4.1).
pub fn effective_youngs(a: &Material, b: &Material) -> f64 {
    1.0 / ((1.0 - a.poisson_ratio.powi(2)) / a.youngs_modulus + (1.0 - b.poisson_ratio.powi(2)) / b.youngs_modulus)
}

/// Effective shear modulus, `1/G* = 2(2−ν1)(1+ν1)/E1 + 2(2−ν2)(1+ν2)/E2` (DESIGN §4.1).
pub fn effective_shear(a: &Material, b: &Material) -> f64 {
    1.0 / (2.0 * (2.0 - a.poisson_ratio) * (1.0 + a.poisson_ratio) / a.youngs_modulus + 2.0 * (2.0 - b.poisson_ratio) * (1.0 + b.poisson_ratio) / b.youngs_modulus)
}

/// Table of contact models indexed by material pair (a, b), body i of material a; (b, a) holds
/// the same law seen from the other side ([`InteractionTable::set`]).
#[derive(Clone, Debug)]
pub struct InteractionTable {
    pub materials: Vec<Material>,
    models: Vec<Option<ContactModel>>,
}

#[derive(Debug, thiserror::Error)]
#[error("no interaction defined for material pair ({a}, {b}); add an [[interaction]] with materials = [\"{a}\", \"{b}\"]")]
pub struct MissingPair {
    pub a: String,
    pub b: String,
}

impl InteractionTable {
    pub fn new(materials: Vec<Material>) -> Self {
        let n = materials.len();
        InteractionTable { materials, models: vec![None; n * n] }
    }

    pub fn n_materials(&self) -> usize {
        self.materials.len()
    }

    /// Sets the law between materials a and b: `model` with a's sphere as body i, and the
    /// same law seen from b's sphere for the pairs whose body i is of material b.
    pub fn set(&mut self, a: usize, b: usize, model: ContactModel) {
        let n = self.n_materials();
        self.models[b * n + a] = Some(model.seen_from_j());
        self.models[a * n + b] = Some(model);
    }

    pub fn get(&self, a: usize, b: usize) -> Option<&ContactModel> {
        self.models[a * self.n_materials() + b].as_ref()
    }

    /// Checks that every pair among `used` has a model (fail loudly on setup gaps).
    pub fn check_pairs(&self, used: &[usize]) -> Result<(), MissingPair> {
        for (k, &a) in used.iter().enumerate() {
            for &b in &used[k..] {
                if self.get(a, b).is_none() {
                    return Err(MissingPair { a: self.materials[a].name.clone(), b: self.materials[b].name.clone() });
                }
            }
        }
        Ok(())
    }

    /// Dense lookup copy used by the hot loop (no Option checks there).
    pub fn dense(&self) -> Vec<ContactModel> {
        self.models.iter().map(|m| m.clone().unwrap_or(ContactModel::None)).collect()
    }
}
