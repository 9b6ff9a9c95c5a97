//! Prescribed nodal loads for `solid run`: a CSV time series with the header
//! `step,node,fx,fy,fz` (fluid step, node id, force). The forces given for a step are held
//! from that fluid step until the next step that appears (piecewise constant, like the fluid
//! coupling); nodes not listed for a step carry no load. A file with only step 0 is a
//! constant load. Read with the `csv` crate (fields trimmed; a row of the wrong width is
//! reported with the columns expected).

use crate::error::SolidError;

/// The expected header.
pub const HEADER: &str = "step,node,fx,fy,fz";

/// A piecewise-constant load history.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LoadSeries {
    /// Steps at which a new load frame starts, increasing.
    pub steps: Vec<u64>,
    /// One force per node for each frame.
    pub frames: Vec<Vec<[f64; 3]>>,
}

impl LoadSeries {
    /// No load at all.
    pub fn zero(nodes: usize) -> LoadSeries {
        LoadSeries {
            steps: vec![0],
            frames: vec![vec![[0.0; 3]; nodes]],
        }
    }

    /// Parses `text` (named `path` in messages) for a plate of `nodes` nodes. Errors name
    /// the file, the line and the column.
    pub fn parse(text: &str, path: &str, nodes: usize) -> Result<LoadSeries, SolidError> {
        let bad = |line: u64, reason: String| SolidError::Loads {
            path: if line == 0 {
                path.to_string()
            } else {
                format!("{path}:{line}")
            },
            reason,
        };
        // Flexible: a row of the wrong width is reported below with the expected columns.
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .flexible(true)
            .from_reader(text.as_bytes());
        let header = reader
            .headers()
            .map(|h| h.iter().collect::<Vec<_>>().join(",").replace(' ', ""))
            .unwrap_or_default();
        if header != HEADER {
            return Err(bad(
                1,
                format!("wrong columns: expected the header `{HEADER}`, got `{header}`"),
            ));
        }
        // The line of a record, counted here: the csv crate's own count leaves out the blank
        // lines it skips, and a record's offset is where those blank lines begin. Offsets
        // only grow, so counting goes on from the last one.
        let bytes = text.as_bytes();
        let (mut at, mut line) = (0usize, 1u64);
        let mut line_of = |pos: Option<&csv::Position>| {
            let Some(p) = pos else { return 0 };
            let mut to = (p.byte() as usize).clamp(at, bytes.len());
            while to < bytes.len() && matches!(bytes[to], b'\n' | b'\r') {
                to += 1;
            }
            line += bytes[at..to].iter().filter(|&&b| b == b'\n').count() as u64;
            at = to;
            line
        };
        let mut series = LoadSeries::default();
        for record in reader.records() {
            let record = match record {
                Ok(r) => r,
                Err(e) => return Err(bad(line_of(e.position()), e.to_string())),
            };
            let ln = line_of(record.position());
            // The csv crate skips empty lines; a line of blanks is one empty field.
            if record.iter().all(str::is_empty) {
                continue;
            }
            if record.len() != 5 {
                return Err(bad(
                    ln,
                    format!("expected 5 columns ({HEADER}), got {}", record.len()),
                ));
            }
            let step: u64 = record[0]
                .parse()
                .map_err(|_| bad(ln, format!("step: not a whole number: `{}`", &record[0])))?;
            let node: usize = record[1]
                .parse()
                .map_err(|_| bad(ln, format!("node: not a whole number: `{}`", &record[1])))?;
            if node >= nodes {
                return Err(bad(
                    ln,
                    format!("node: {node} out of range (the plate has {nodes} nodes)"),
                ));
            }
            let mut f = [0.0; 3];
            for c in 0..3 {
                let name = ["fx", "fy", "fz"][c];
                let v: f64 = record[2 + c]
                    .parse()
                    .map_err(|_| bad(ln, format!("{name}: not a number: `{}`", &record[2 + c])))?;
                if !v.is_finite() {
                    return Err(bad(ln, format!("{name}: must be a finite number, got {v}")));
                }
                f[c] = v;
            }
            match series.steps.last() {
                Some(&last) if last == step => {}
                Some(&last) if last > step => {
                    return Err(bad(
                        ln,
                        format!("step: {step} comes after step {last}; steps must increase"),
                    ))
                }
                _ => {
                    series.steps.push(step);
                    series.frames.push(vec![[0.0; 3]; nodes]);
                }
            }
            let frame = series.frames.last_mut().expect("a frame was just pushed");
            for c in 0..3 {
                frame[node][c] += f[c];
            }
        }
        if series.steps.is_empty() {
            return Err(bad(0, "no load rows after the header".into()));
        }
        Ok(series)
    }

    /// Index of the frame in force at fluid step `step` (None before the first frame).
    pub fn frame_at(&self, step: u64) -> Option<usize> {
        match self.steps.partition_point(|&s| s <= step) {
            0 => None,
            k => Some(k - 1),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Frames sum the rows of a step; errors name the file, the line (blank lines counted)
    /// and the column.
    #[test]
    fn parses_and_names_the_line_and_column() {
        let ok = LoadSeries::parse(
            "step, node, fx, fy, fz\n0,1,1,2,3\n\n0,1,1,0,0\n5,0,0,0,-1\n",
            "l.csv",
            2,
        )
        .unwrap();
        assert_eq!(ok.steps, [0, 5]);
        assert_eq!(ok.frames[0], [[0.0; 3], [2.0, 2.0, 3.0]]);
        assert_eq!(ok.frames[1], [[0.0, 0.0, -1.0], [0.0; 3]]);
        let err = LoadSeries::parse("step,node,fx,fy,fz\n0,0,1,2,3\n\n0,1,x,0,0\n", "l.csv", 2)
            .unwrap_err()
            .to_string();
        assert_eq!(err, "l.csv:4: fx: not a number: `x`");
        let err = LoadSeries::parse("step,node,fx,fy,fz\n0,0,1\n", "l.csv", 2)
            .unwrap_err()
            .to_string();
        assert!(err.starts_with("l.csv:2: expected 5 columns"), "{err}");
    }
}
