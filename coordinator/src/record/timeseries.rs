//! `timeseries.csv`: one line per step, columns `step` then [`crate::swimmer::COLUMNS`].
//! Numbers are written in Rust's shortest round-trip form, so the file holds the exact
//! values (two runs agree bit for bit exactly when their files are byte-identical).

use crate::swimmer::{Row, COLUMNS};
use std::io::Write;
use std::path::Path;

/// Writes `rows` to `path`.
pub fn write(path: &Path, rows: &[Row]) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    write!(w, "step")?;
    for c in COLUMNS {
        write!(w, ",{c}")?;
    }
    writeln!(w)?;
    for r in rows {
        write!(w, "{}", r.step)?;
        for v in r.values {
            write!(w, ",{v:?}")?;
        }
        writeln!(w)?;
    }
    w.into_inner().map_err(|e| e.into_error())?.sync_all()
}
