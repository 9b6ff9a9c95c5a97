//! `timeseries.csv`: one line per step, columns `step` then [`crate::swimmer::COLUMNS`],
//! written with the `csv` crate. Numbers are written in Rust's shortest round-trip form, so
//! the file holds the exact values (two runs agree bit for bit exactly when their files are
//! byte-identical). The file is appended as the run goes ([`super::live::LiveFiles`]).

use crate::swimmer::{Row, COLUMNS};
use std::io::Write;

/// Writes the header line.
pub fn write_header<W: Write>(w: &mut csv::Writer<W>) -> csv::Result<()> {
    w.write_record(std::iter::once("step").chain(COLUMNS))
}

/// Writes the line of `row`.
pub fn write_row<W: Write>(w: &mut csv::Writer<W>, row: &Row) -> csv::Result<()> {
    w.write_field(row.step.to_string())?;
    for v in row.values {
        w.write_field(format!("{v:?}"))?;
    }
    w.write_record(None::<&[u8]>)
}
