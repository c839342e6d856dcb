//! Append-only CSV time series that can be truncated back to a checkpoint on resume.

use std::io::{BufRead, Write};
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

    /// Reopens an existing file keeping its header and first `rows` rows (resume).
    pub fn resume(path: &Path, rows: usize) -> std::io::Result<SeriesWriter> {
        let f = std::fs::File::open(path)?;
        let kept: Vec<String> = std::io::BufReader::new(f).lines().take(rows + 1).collect::<Result<_, _>>()?;
        if kept.len() != rows + 1 {
            return Err(std::io::Error::other(format!("{}: has fewer rows than the checkpoint records", path.display())));
        }
        let mut file = std::io::BufWriter::new(std::fs::File::create(path)?);
        for l in &kept {
            writeln!(file, "{l}")?;
        }
        Ok(SeriesWriter { path: path.to_path_buf(), file, rows })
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
