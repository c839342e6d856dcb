//! The t-family (seed 001 eq. A11): t_n, the percentage of the progeny passing 1/n of the
//! parent size, as a function of t10 through regularised incomplete beta functions,
//! `t_n = 100 · I_{t10/100}(α_n, β_n)`, and the cumulative passing curve the t_n imply.

use statrs::function::beta::beta_reg;

/// One (n, α_n, β_n) row.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Row {
    pub n: f64,
    pub alpha: f64,
    pub beta: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct TFamily {
    /// Rows sorted by n, each n > 1; n = 10 is t10 itself and is added when missing.
    rows: Vec<Row>,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum TFamilyError {
    #[error("row {index}: {message}")]
    Row { index: usize, message: String },
    #[error("{0}")]
    Table(String),
}

impl TFamily {
    pub fn new(rows: &[Row]) -> Result<TFamily, TFamilyError> {
        if rows.len() < 2 {
            return Err(TFamilyError::Table(format!("at least two (n, alpha, beta) rows are needed (got {})", rows.len())));
        }
        for (index, r) in rows.iter().enumerate() {
            if !(r.n > 1.0 && r.n.is_finite()) {
                return Err(TFamilyError::Row { index, message: format!("n must be > 1 (got {})", r.n) });
            }
            if !(r.alpha > 0.0 && r.beta > 0.0 && r.alpha.is_finite() && r.beta.is_finite()) {
                return Err(TFamilyError::Row { index, message: format!("alpha and beta must be positive (got {} / {})", r.alpha, r.beta) });
            }
        }
        let mut rows = rows.to_vec();
        rows.sort_by(|a, b| a.n.total_cmp(&b.n));
        for w in rows.windows(2) {
            if w[0].n == w[1].n {
                return Err(TFamilyError::Table(format!("n = {} appears twice", w[0].n)));
            }
        }
        Ok(TFamily { rows })
    }

    pub fn rows(&self) -> &[Row] {
        &self.rows
    }

    /// t_n in percent for a row (eq. A11).
    pub fn tn(row: &Row, t10: f64) -> f64 {
        100.0 * beta_reg(row.alpha, row.beta, (t10 / 100.0).clamp(0.0, 1.0))
    }

    /// The passing curve for one t10: (relative size x = 1/n, fraction passing), from x = 1
    /// (100 %) down through the rows, t10 at x = 0.1 included, sorted by decreasing x.
    pub fn curve(&self, t10: f64) -> Vec<(f64, f64)> {
        let mut pts = vec![(1.0, 1.0)];
        let mut have_ten = false;
        for r in &self.rows {
            if r.n == 10.0 {
                have_ten = true;
            }
            pts.push((1.0 / r.n, Self::tn(r, t10) / 100.0));
        }
        if !have_ten {
            pts.push((0.1, t10 / 100.0));
        }
        pts.sort_by(|a, b| b.0.total_cmp(&a.0));
        // Passing must not rise towards smaller sizes (a fitted table can cross slightly).
        for k in 1..pts.len() {
            pts[k].1 = pts[k].1.min(pts[k - 1].1);
        }
        pts
    }

    /// Fraction of the parent mass passing the relative size x ∈ (0, 1]: log-linear between
    /// the curve's points; below the last point a power law through the last two (a
    /// Gaudin–Schuhmann tail).
    pub fn passing(curve: &[(f64, f64)], x: f64) -> f64 {
        if x >= 1.0 {
            return 1.0;
        }
        for w in curve.windows(2) {
            let ((x0, p0), (x1, p1)) = (w[0], w[1]);
            if x <= x0 && x >= x1 {
                let s = (x.ln() - x0.ln()) / (x1.ln() - x0.ln());
                return p0 + s * (p1 - p0);
            }
        }
        let n = curve.len();
        let ((xa, pa), (xb, pb)) = (curve[n - 2], curve[n - 1]);
        if pb <= 0.0 || pa <= 0.0 {
            return 0.0;
        }
        let m = (pa.ln() - pb.ln()) / (xa.ln() - xb.ln());
        pb * (x / xb).powf(m.max(0.0))
    }
}
