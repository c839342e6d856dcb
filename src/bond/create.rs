//! Bond creation after packing (DESIGN §4.2): every pair of spheres of the same cluster whose
//! centres are close enough by the chosen rule gets a stress-free bond.

use super::laws::{BondLaw, SizeStrength, equivalent_diameter};
use super::{BondParams, Bonds};
use crate::neighbours::kd::pairs_within;
use crate::particles::{NO_CLUSTER, Particles};
use rand::RngExt;
use serde::{Deserialize, Serialize};

/// Which pairs are bonded.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum BondRule {
    /// EDEM's "contact radius": bond when `d ≤ f (rA + rB)` (f = 1.15 for 1.15 mm contact
    /// radius on 1.0 mm fractions in seeds 003/004).
    ContactRadius(f64),
    /// Bond when the surface gap `d − rA − rB` is at most this many metres.
    Gap(f64),
}

/// Bond radius R̄.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum RadiusRule {
    /// `R̄ = λ̄ min(rA, rB)` (P&C eq. 7).
    Multiplier(f64),
    /// A given radius, m (EDEM's "bonded disc radius").
    Fixed(f64),
}

/// Optional per-bond scatter of σ̄c and τ̄c, drawn independently for each bond (seeded).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum StrengthScatter {
    None,
    /// Normal with this coefficient of variation, truncated at zero.
    Normal {
        cov: f64,
    },
    /// Weibull with this shape modulus m, scaled so the mean is the given strength.
    Weibull {
        modulus: f64,
    },
}

fn draw(mean: f64, scatter: StrengthScatter, rng: &mut impl rand::Rng) -> f64 {
    match scatter {
        StrengthScatter::None => mean,
        StrengthScatter::Normal { cov } => {
            // Box–Muller.
            let u1: f64 = rng.random_range(f64::MIN_POSITIVE..1.0);
            let u2: f64 = rng.random_range(0.0..1.0);
            let z = (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos();
            (mean * (1.0 + cov * z)).max(1e-6 * mean)
        }
        StrengthScatter::Weibull { modulus } => {
            // Mean of Weibull(λ, m) = λ Γ(1 + 1/m).
            let scale = mean / statrs::function::gamma::gamma(1.0 + 1.0 / modulus);
            let u: f64 = rng.random_range(f64::MIN_POSITIVE..1.0);
            scale * (-u.ln()).powf(1.0 / modulus)
        }
    }
}

/// Bonds all pairs of spheres in the same cluster (cluster ≠ NO_CLUSTER) selected by `rule`,
/// in (i, j) order; strengths drawn from `rng` in that order (reproducible).
pub fn create_bonds(p: &Particles, rule: BondRule, radius: RadiusRule, params: &BondParams, scatter: StrengthScatter, rng: &mut impl rand::Rng) -> Bonds {
    create_bonds_where(p, |_| true, rule, radius, params, scatter, rng)
}

/// As [`create_bonds`], restricted to the spheres for which `include` holds (e.g. one material).
pub fn create_bonds_where(p: &Particles, include: impl Fn(usize) -> bool, rule: BondRule, radius: RadiusRule, params: &BondParams, scatter: StrengthScatter, rng: &mut impl rand::Rng) -> Bonds {
    let family = BondFamily { rule, radius, params: params.clone(), scatter, law: BondLaw::default(), size: None };
    create_family(p, include, &family, rng)
}

/// Everything a `[[bond]]` table says about the bonds it creates.
#[derive(Clone, Debug, PartialEq)]
pub struct BondFamily {
    pub rule: BondRule,
    pub radius: RadiusRule,
    pub params: BondParams,
    pub scatter: StrengthScatter,
    pub law: BondLaw,
    /// Strengths scaled by the size of the cluster each bond belongs to (see [`super::laws`]).
    pub size: Option<SizeStrength>,
}

/// Equivalent diameter `(6V/π)^⅓` of each cluster's spheres among the included ones, by
/// cluster id (what the size-dependent strength reads).
pub fn cluster_diameters(p: &Particles, include: impl Fn(usize) -> bool) -> std::collections::BTreeMap<u32, f64> {
    let mut volume = std::collections::BTreeMap::new();
    for k in 0..p.len() {
        if p.cluster[k] != NO_CLUSTER && include(k) {
            *volume.entry(p.cluster[k]).or_insert(0.0) += 4.0 / 3.0 * std::f64::consts::PI * p.radius[k].powi(3);
        }
    }
    volume.into_iter().map(|(c, v)| (c, equivalent_diameter(v))).collect()
}

/// Bonds one family: all pairs of spheres in the same cluster among the included ones,
/// selected by the family's rule, in (i, j) order; strengths drawn from `rng` in that order
/// (reproducible), then scaled by the cluster's size factor when the family has one.
pub fn create_family(p: &Particles, include: impl Fn(usize) -> bool, family: &BondFamily, rng: &mut impl rand::Rng) -> Bonds {
    let rmax = p.max_radius();
    let reach = match family.rule {
        BondRule::ContactRadius(f) => (f - 1.0).max(0.0) * 2.0 * rmax,
        BondRule::Gap(g) => g.max(0.0),
    };
    let diameters = family.size.map(|_| cluster_diameters(p, &include));
    let (pi, pj) = pairs_within(&p.pos, &p.radius, reach * 1.000_001 + 1e-12);
    let mut bonds = Bonds::default();
    bonds.laws.push(family.law);
    for (&i, &j) in pi.iter().zip(&pj) {
        let (a, b) = (i as usize, j as usize);
        if p.cluster[a] == NO_CLUSTER || p.cluster[a] != p.cluster[b] || !include(a) || !include(b) {
            continue;
        }
        let d = (p.pos[b] - p.pos[a]).norm();
        let sum = p.radius[a] + p.radius[b];
        let ok = match family.rule {
            BondRule::ContactRadius(f) => d <= f * sum,
            BondRule::Gap(g) => d - sum <= g,
        };
        if !ok {
            continue;
        }
        let rb = match family.radius {
            RadiusRule::Multiplier(l) => l * p.radius[a].min(p.radius[b]),
            RadiusRule::Fixed(r) => r,
        };
        let mut sc = draw(family.params.tensile_strength, family.scatter, rng);
        let mut tc = draw(family.params.shear_strength, family.scatter, rng);
        if let (Some(size), Some(dia)) = (&family.size, &diameters) {
            let f = size.factor(dia[&p.cluster[a]]);
            sc *= f;
            tc *= f;
        }
        let n = (p.pos[b] - p.pos[a]) / d;
        bonds.push(i, j, n, d, rb, &family.params, sc, tc);
        // The model's own set-up (and draws, after the strengths: a model that draws nothing
        // leaves the strength draws of the others unchanged).
        let last = bonds.len() - 1;
        family.law.model.install(&mut bonds.models, last, rb, n, rng);
    }
    bonds.build_adjacency(p.len());
    bonds
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weibull_and_normal_scatter_keep_the_mean() {
        use rand::SeedableRng;
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(5);
        for s in [StrengthScatter::Weibull { modulus: 5.0 }, StrengthScatter::Normal { cov: 0.2 }] {
            let n = 200_000;
            let mean = (0..n).map(|_| draw(36e6, s, &mut rng)).sum::<f64>() / n as f64;
            assert!((mean / 36e6 - 1.0).abs() < 0.005, "{s:?}: {mean}");
        }
    }
}
