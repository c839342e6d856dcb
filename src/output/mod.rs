//! Outputs: CSV time series and particle files, VTK for ParaView, summary.json, checkpoints.
//! Files that mark a result as complete are written atomically (temporary file, then rename).

pub mod particle_csv;
pub mod plot;
pub mod timeseries;
pub mod vtk;

use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` via a temporary file and a rename, so a reader never sees a
/// half-written file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = path.with_extension("tmp");
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}

/// Peak resident memory of this process (VmHWM), bytes; None where /proc is unavailable.
pub fn peak_memory_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// FNV-1a hash (identifies the scenario text a checkpoint belongs to).
pub fn fnv1a(text: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// A well-mixed 64-bit hash of a text, for seeding from names: FNV-1a leaves texts that differ
/// only in their last bytes ("…-0", "…-1") within 1e-7 of each other in the high bits, so a
/// SplitMix64 finaliser (Steele, Lea & Flood 2014) mixes every bit.
pub fn mixed_hash(text: &str) -> u64 {
    let mut h = fnv1a(text);
    h = (h ^ (h >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    h = (h ^ (h >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    h ^ (h >> 31)
}
