//! Particle CSV interchange: header row with at least `x,y,z,radius` (metres), optional
//! `cluster`, `vx,vy,vz`; extra columns are ignored on input.

use crate::math::Vec3;
use crate::particles::{NO_CLUSTER, Particles};
use std::path::Path;

#[derive(Clone, Debug, PartialEq)]
pub struct CsvSphere {
    pub pos: Vec3,
    pub radius: f64,
    pub vel: Vec3,
    pub cluster: u32,
}

#[derive(Debug, thiserror::Error)]
#[error("{file}: {message}")]
pub struct CsvError {
    pub file: String,
    pub message: String,
}

pub fn read(path: &Path) -> Result<Vec<CsvSphere>, CsvError> {
    read_grouped_by(path, "cluster")
}

/// Like [`read`], with the cluster id taken from the column `cluster_column` (for example
/// `fragment`, the bonded-cluster label `bpm run` writes after breakage).
pub fn read_grouped_by(path: &Path, cluster_column: &str) -> Result<Vec<CsvSphere>, CsvError> {
    let err = |message: String| CsvError { file: path.display().to_string(), message };
    let mut rdr = csv::ReaderBuilder::new().trim(csv::Trim::All).from_path(path).map_err(|e| err(e.to_string()))?;
    let headers = rdr.headers().map_err(|e| err(e.to_string()))?.clone();
    let col = |name: &str| headers.iter().position(|h| h.eq_ignore_ascii_case(name));
    let required = ["x", "y", "z", "radius"];
    let idx: Vec<usize> = required
        .iter()
        .map(|n| col(n).ok_or_else(|| err(format!("missing column `{n}`; the header must contain x,y,z,radius (metres), found {:?}", headers.iter().collect::<Vec<_>>()))))
        .collect::<Result<_, _>>()?;
    let vel_idx = [col("vx"), col("vy"), col("vz")];
    let cluster_idx = col(cluster_column);
    let mut out = Vec::new();
    for (row, rec) in rdr.records().enumerate() {
        let line = row + 2;
        let rec = rec.map_err(|e| err(format!("line {line}: {e}")))?;
        let num = |i: usize, name: &str| -> Result<f64, CsvError> {
            let s = rec.get(i).unwrap_or("");
            s.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| err(format!("line {line}, column `{name}`: not a finite number: {s:?}")))
        };
        let pos = Vec3::new(num(idx[0], "x")?, num(idx[1], "y")?, num(idx[2], "z")?);
        let radius = num(idx[3], "radius")?;
        if radius <= 0.0 {
            return Err(err(format!("line {line}, column `radius`: must be positive (got {radius})")));
        }
        let mut vel = Vec3::zeros();
        for (k, name) in ["vx", "vy", "vz"].iter().enumerate() {
            if let Some(i) = vel_idx[k] {
                vel[k] = num(i, name)?;
            }
        }
        let cluster = match cluster_idx {
            Some(i) => {
                let s = rec.get(i).unwrap_or("");
                if s.is_empty() || s == "-1" { NO_CLUSTER } else { s.parse::<u32>().map_err(|_| err(format!("line {line}, column `{cluster_column}`: not a non-negative integer: {s:?}")))? }
            }
            None => NO_CLUSTER,
        };
        out.push(CsvSphere { pos, radius, vel, cluster });
    }
    if out.is_empty() {
        return Err(err("no particle rows".into()));
    }
    Ok(out)
}

/// Writes all particles with `id,x,y,z,radius,vx,vy,vz,wx,wy,wz,material,cluster,fragment`
/// (cluster −1 for a free sphere; `fragment`: label of the cluster of intact bonds the sphere
/// belongs to now, −1 when not given).
pub fn write(path: &Path, p: &Particles, fragments: Option<&[usize]>) -> std::io::Result<()> {
    let mut w = csv::Writer::from_path(path)?;
    w.write_record(["id", "x", "y", "z", "radius", "vx", "vy", "vz", "wx", "wy", "wz", "material", "cluster", "fragment"])?;
    for i in 0..p.len() {
        let c = if p.cluster[i] == NO_CLUSTER { "-1".to_string() } else { p.cluster[i].to_string() };
        let (x, v, o) = (p.pos[i], p.vel[i], p.omega[i]);
        w.write_record(&[
            p.id[i].to_string(),
            x.x.to_string(),
            x.y.to_string(),
            x.z.to_string(),
            p.radius[i].to_string(),
            v.x.to_string(),
            v.y.to_string(),
            v.z.to_string(),
            o.x.to_string(),
            o.y.to_string(),
            o.z.to_string(),
            p.material[i].to_string(),
            c,
            fragments.map_or("-1".to_string(), |f| f[i].to_string()),
        ])?;
    }
    w.flush()
}
