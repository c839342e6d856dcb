//! Append-only CSV time series that can be truncated back to a checkpoint on resume.

use std::io::{BufRead, Seek, Write};
use std::path::{Path, PathBuf};

pub struct SeriesWriter {
    path: PathBuf,
    file: std::io::BufWriter<std::fs::File>,
    pub rows: usize,
}

impl SeriesWriter {
    /// Starts a new file with this header.
    pub fn create(path: &Path, header: &[&str]) -> std::io::Result<SeriesWriter> {
        let mut file = std::io::BufWriter::new(std::fs::File::create(path)?);
        writeln!(file, "{}", header.join(","))?;
        Ok(SeriesWriter { path: path.to_path_buf(), file, rows: 0 })
    }

    /// Reopens an existing file keeping its header and first `rows` rows (resume). The file is
    /// cut back in place (one `set_len`), so a run killed again at any moment still has every
    /// row its checkpoint counts — rewriting it through a buffer would leave it short until the
    /// next flush, and a second resume would then be refused.
    pub fn resume(path: &Path, rows: usize) -> std::io::Result<SeriesWriter> {
        let mut reader = std::io::BufReader::new(std::fs::File::open(path)?);
        let (mut kept_bytes, mut line) = (0u64, Vec::new());
        for _ in 0..rows + 1 {
            line.clear();
            let n = reader.read_until(b'\n', &mut line)?;
            if n == 0 || line.last() != Some(&b'\n') {
                return Err(std::io::Error::other(format!("{}: has fewer rows than the checkpoint records", path.display())));
            }
            kept_bytes += n as u64;
        }
        let mut f = std::fs::OpenOptions::new().write(true).open(path)?;
        f.set_len(kept_bytes)?;
        f.seek(std::io::SeekFrom::End(0))?;
        Ok(SeriesWriter { path: path.to_path_buf(), file: std::io::BufWriter::new(f), rows })
    }

    pub fn row(&mut self, values: &[f64]) -> std::io::Result<()> {
        let line: Vec<String> = values.iter().map(|v| v.to_string()).collect();
        writeln!(self.file, "{}", line.join(","))?;
        self.rows += 1;
        Ok(())
    }

    /// A row of already formatted fields (for text columns).
    pub fn row_text(&mut self, fields: &[String]) -> std::io::Result<()> {
        writeln!(self.file, "{}", fields.join(","))?;
        self.rows += 1;
        Ok(())
    }

    pub fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
}

#[cfg(test)]
mod tests {
    use super::SeriesWriter;

    /// Resume cuts the file back at once (no buffered rewrite that a kill could leave short),
    /// appends after the kept rows, and refuses a checkpoint counting more rows than the file has.
    #[test]
    fn resume_cuts_back_in_place_and_appends() {
        let dir = std::env::temp_dir().join(format!("bpm-series-resume-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("s.csv");
        let mut w = SeriesWriter::create(&path, &["t", "x"]).unwrap();
        for k in 0..5 {
            w.row(&[k as f64, 0.5 * k as f64]).unwrap();
        }
        w.flush().unwrap();
        drop(w);
        let mut w = SeriesWriter::resume(&path, 3).unwrap();
        // Before any flush the file already holds exactly the kept rows.
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "t,x\n0,0\n1,0.5\n2,1\n");
        w.row(&[7.0, 8.0]).unwrap();
        w.flush().unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "t,x\n0,0\n1,0.5\n2,1\n7,8\n");
        assert_eq!(w.rows, 4);
        drop(w);
        let err = SeriesWriter::resume(&path, 5).err().expect("a checkpoint past the file's end is refused");
        assert!(err.to_string().contains("fewer rows"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
