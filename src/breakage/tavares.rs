//! Tavares breakage model (seed 001 appendix A.2; Tavares & King). A particle of size d has a
//! specific fracture energy E drawn from an upper-truncated log-normal distribution
//!
//!   P0(E) = ½ (1 + erf((ln E* − ln E50) / √(2σ²)))          (A5)
//!   E* = Emax E / (Emax − E)                                  (A6)
//!   E50 = E∞ (1 + (d0/d)^φ)                                   (A7)
//!
//! An impact of specific energy ΔE below the current E_{n−1} damages it,
//!
//!   E_n = E_{n−1} (1 − D)                                     (A8)
//!   D = ((2γ / (2γ − 5 D* + 5)) · ΔE / E_{n−1})^(2γ/5)        (A9)
//!
//! and one at or above it breaks the particle with
//!
//!   t10 = A (1 − exp(−b′ ΔE / E50))                           (A10)
//!
//! and t_n from t10 by incomplete beta functions (A11, [`super::tfamily`]).
//!
//! A9 is implicit, as Tavares & King (1998, Int. J. Miner. Process. 54; 2002, Powder Technol.
//! 123) solve it: D*, the damage in the bracket, is the impact's own D, so D is the least
//! root of D = f(D) in [0, 1) (f grows with D; f(0) > 0 and f(1) = (ΔE/E_{n−1})^(2γ/5) < 1 below
//! the current strength, so the root exists). The seed's notation D*_n leaves this open; the
//! explicit reading (D* = the damage before the impact) under-predicts the damage of a fresh
//! particle by the first-order term (e.g. 0.16 instead of 0.18 at ΔE = 0.6 E, γ̃ = 5).
//!
//! Readings of the appendix where it is silent: `e` in A10 is the median fracture energy
//! E50(d); Emax, the truncation of the distribution, is not in the seed's table 3 and is
//! given as a multiple of E50 (`e_max_ratio`).

use super::Outcome;
use statrs::function::erf::{erf, erf_inv};

#[derive(Clone, Debug, PartialEq)]
pub struct Tavares {
    /// E∞, J/kg.
    pub e_inf: f64,
    /// d0, m.
    pub d0: f64,
    pub phi: f64,
    /// σ of ln E.
    pub sigma: f64,
    /// Emax / E50(d).
    pub e_max_ratio: f64,
    /// γ̃, damage accumulation coefficient.
    pub gamma: f64,
    /// Ã, percent.
    pub a: f64,
    /// b′.
    pub b_prime: f64,
}

/// The dynamic state of one particle: its current fracture energy and the one it started with.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Strength {
    pub initial: f64,
    pub current: f64,
    /// Impacts survived.
    pub impacts: u32,
}

impl Tavares {
    /// Seed 001 table 3 (copper ore) with Emax = 10 E50 (not in the table: an assumption).
    pub fn copper_ore() -> Tavares {
        Tavares { e_inf: 213.5, d0: 8.07e-3, phi: 1.22, sigma: 0.799, e_max_ratio: 10.0, gamma: 5.0, a: 67.7, b_prime: 0.029 }
    }

    /// Median specific fracture energy of size d (m), J/kg (A7).
    pub fn e50(&self, d: f64) -> f64 {
        self.e_inf * (1.0 + (self.d0 / d).powf(self.phi))
    }

    pub fn e_max(&self, d: f64) -> f64 {
        self.e_max_ratio * self.e50(d)
    }

    /// Cumulative fraction of particles of size d with fracture energy ≤ e (A5, A6).
    pub fn p0(&self, e: f64, d: f64) -> f64 {
        let emax = self.e_max(d);
        if e <= 0.0 {
            return 0.0;
        }
        if e >= emax {
            return 1.0;
        }
        let e_star = emax * e / (emax - e);
        0.5 * (1.0 + erf((e_star.ln() - self.e50(d).ln()) / (2.0 * self.sigma * self.sigma).sqrt()))
    }

    /// The fracture energy at cumulative probability u ∈ (0, 1): the inverse of A5–A6.
    pub fn sample(&self, d: f64, u: f64) -> Strength {
        let u = u.clamp(1e-12, 1.0 - 1e-12);
        let ln_star = self.e50(d).ln() + (2.0 * self.sigma * self.sigma).sqrt() * erf_inv(2.0 * u - 1.0);
        let (e_star, emax) = (ln_star.exp(), self.e_max(d));
        let e = e_star * emax / (emax + e_star);
        Strength { initial: e, current: e, impacts: 0 }
    }

    /// The right-hand side of A9 for a damage D* in its bracket: f(D*) for an impact ΔE on a
    /// particle at E_{n−1}.
    pub fn damage(&self, de: f64, e_prev: f64, d_star: f64) -> f64 {
        let g = self.gamma;
        ((2.0 * g / (2.0 * g - 5.0 * d_star + 5.0)) * de / e_prev).powf(2.0 * g / 5.0).min(1.0)
    }

    /// Damage of an impact ΔE on a particle at E_{n−1}: A9 solved implicitly, the least root
    /// of D = f(D) (see the module note). The iteration D ← f(D) from 0 climbs monotonically to
    /// it (f is increasing); a last Newton-free bisection on the bracket it leaves sharpens it.
    /// 1 when ΔE ≥ E_{n−1} (the particle breaks).
    pub fn damage_implicit(&self, de: f64, e_prev: f64) -> f64 {
        if de >= e_prev {
            return 1.0;
        }
        if de <= 0.0 {
            return 0.0;
        }
        let mut d = 0.0;
        for _ in 0..10_000 {
            let next = self.damage(de, e_prev, d);
            if next - d <= 1e-15 {
                d = next;
                break;
            }
            d = next;
        }
        // d is at (or just below) the least fixed point: g = f − id changes sign within
        // [d, d + 1e-9]; bisect it to round-off.
        let g = |x: f64| self.damage(de, e_prev, x) - x;
        let (mut lo, mut hi) = (d, (d + 1e-9).min(1.0));
        if g(hi) <= 0.0 {
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if g(mid) > 0.0 { lo = mid } else { hi = mid }
            }
            d = 0.5 * (lo + hi);
        }
        d.min(1.0)
    }

    /// t10 of a breakage at specific energy ΔE of a particle of size d (A10), percent.
    pub fn t10(&self, de: f64, d: f64) -> f64 {
        self.a * (1.0 - (-self.b_prime * de / self.e50(d)).exp())
    }

    /// One impact of specific energy ΔE (J/kg) on a particle of size d.
    pub fn impact(&self, s: &mut Strength, de: f64, d: f64) -> Outcome {
        if de <= 0.0 {
            return Outcome::Survives;
        }
        if de >= s.current {
            return Outcome::Breaks { t10: self.t10(de, d) };
        }
        let dmg = self.damage_implicit(de, s.current);
        s.current *= 1.0 - dmg; // A8
        s.impacts += 1;
        if s.current <= 0.0 { Outcome::Breaks { t10: self.t10(de, d) } } else { Outcome::Survives }
    }
}

/// Breaks the moment the loading's energy reaches the particle's current fracture energy
/// (drawn when it is first loaded); a loading that ends below it damages the particle (A9).
impl super::BreakageLaw for Tavares {
    fn name(&self) -> &'static str {
        "tavares"
    }
    fn during(&self, memory: &mut super::Loading, spec: f64, _mass: f64, d: f64, u: &mut dyn FnMut() -> f64) -> Option<f64> {
        let s = memory.strength.get_or_insert_with(|| self.sample(d, u()));
        (spec >= s.current).then(|| Tavares::t10(self, spec, d))
    }
    fn at_end(&self, memory: &mut super::Loading, peak: f64, _mass: f64, d: f64) -> Option<f64> {
        // `during` saw the loading first and drew the strength.
        let s = memory.strength.as_mut()?;
        match self.impact(s, peak, d) {
            super::Outcome::Breaks { t10 } => Some(t10),
            super::Outcome::Survives => None,
        }
    }
    fn t10(&self, e: f64, d: f64) -> f64 {
        Tavares::t10(self, e, d)
    }
}
