//! Prescribed nodal loads for `solid run`: a CSV time series with the header
//! `step,node,fx,fy,fz` (fluid step, node id, force). The forces given for a step are held
//! from that fluid step until the next step that appears (piecewise constant, like the fluid
//! coupling); nodes not listed for a step carry no load. A file with only step 0 is a
//! constant load.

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

    /// Parses `text` (named `path` in messages) for a plate of `nodes` nodes.
    pub fn parse(text: &str, path: &str, nodes: usize) -> Result<LoadSeries, SolidError> {
        let bad = |line: usize, reason: String| SolidError::Loads {
            path: if line == 0 {
                path.to_string()
            } else {
                format!("{path}:{line}")
            },
            reason,
        };
        let mut lines = text.lines().enumerate();
        let header = lines
            .next()
            .map(|(_, h)| h.trim().replace(' ', ""))
            .unwrap_or_default();
        if header != HEADER {
            return Err(bad(
                1,
                format!("wrong columns: expected the header `{HEADER}`, got `{header}`"),
            ));
        }
        let mut series = LoadSeries::default();
        for (k, line) in lines {
            let ln = k + 1;
            if line.trim().is_empty() {
                continue;
            }
            let cols: Vec<&str> = line.split(',').map(str::trim).collect();
            if cols.len() != 5 {
                return Err(bad(
                    ln,
                    format!("expected 5 columns ({HEADER}), got {}", cols.len()),
                ));
            }
            let step: u64 = cols[0]
                .parse()
                .map_err(|_| bad(ln, format!("step: not a whole number: `{}`", cols[0])))?;
            let node: usize = cols[1]
                .parse()
                .map_err(|_| bad(ln, format!("node: not a whole number: `{}`", cols[1])))?;
            if node >= nodes {
                return Err(bad(
                    ln,
                    format!("node: {node} out of range (the plate has {nodes} nodes)"),
                ));
            }
            let mut f = [0.0; 3];
            for c in 0..3 {
                let name = ["fx", "fy", "fz"][c];
                let v: f64 = cols[2 + c]
                    .parse()
                    .map_err(|_| bad(ln, format!("{name}: not a number: `{}`", cols[2 + c])))?;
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
