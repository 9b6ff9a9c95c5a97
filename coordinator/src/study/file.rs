//! Study files: a base spec (a path or an inline `[base]` table), named sweep axes over any
//! spec keys (a list of values, or start/stop/step; several keys moved in lockstep), cases to
//! leave out, the periods to run, the quantities to tabulate and the figures to draw.
//! The keys are documented in docs/STUDIES.md ("The study command").
//!
//! Loading checks everything a user can get wrong before anything runs: unknown keys (named
//! with their dotted path), empty axes, swept keys the spec does not have (each case is
//! planned like `coordinator run` would plan it), quantities and figure axes that do not
//! exist.

use super::resolution::Resolution;
use super::results::QUANTITIES;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Why a study file cannot be used (exit code 2).
#[derive(Debug, thiserror::Error)]
pub enum StudyFileError {
    /// The file cannot be read.
    #[error("{path}: cannot read: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A key is unknown, missing, of the wrong type or has a bad value.
    #[error("{path}: {key}: {message}")]
    Key {
        /// The file.
        path: PathBuf,
        /// Dotted key, e.g. `axis[0].values` or `study.perods`.
        key: String,
        /// What is wrong.
        message: String,
    },
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Raw {
    study: RawStudy,
    base: Option<toml::Table>,
    #[serde(default)]
    axis: Vec<RawAxis>,
    #[serde(default)]
    exclude: Vec<toml::Table>,
    #[serde(default)]
    figure: Vec<RawFigure>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStudy {
    name: Option<String>,
    description: Option<String>,
    base: Option<PathBuf>,
    resolution: Option<Resolution>,
    periods: Option<f64>,
    #[serde(default)]
    set: Vec<String>,
    quantities: Option<Vec<String>>,
    checkpoint_every: Option<f64>,
    #[serde(default)]
    vorticity: bool,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAxis {
    name: String,
    key: Option<String>,
    keys: Option<Vec<String>>,
    values: Option<Vec<toml::Value>>,
    start: Option<f64>,
    stop: Option<f64>,
    step: Option<f64>,
    labels: Option<Vec<String>>,
    label: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum OneOrMany {
    One(String),
    Many(Vec<String>),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFigure {
    name: String,
    title: Option<String>,
    x: String,
    y: OneOrMany,
    series: Option<String>,
    #[serde(rename = "where", default)]
    filter: toml::Table,
    x_label: Option<String>,
    y_label: Option<String>,
}

/// One sweep axis: `keys` move together, `values[i]` holds one value per key.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// Name (case ids, figures, `[[exclude]]`).
    pub name: String,
    /// Spec keys set by the axis.
    pub keys: Vec<String>,
    /// Per point, one value per key.
    pub values: Vec<Vec<toml::Value>>,
    /// Per point, its label (case ids and legends).
    pub labels: Vec<String>,
    /// Axis title in figures (e.g. `φ = ω/ω₁f`).
    pub label: String,
}

impl Axis {
    /// The numeric value of point `i` (its first key's), if it is a number.
    pub fn number(&self, i: usize) -> Option<f64> {
        match &self.values[i][0] {
            toml::Value::Float(f) => Some(*f),
            toml::Value::Integer(n) => Some(*n as f64),
            _ => None,
        }
    }
}

/// The `x` of a figure that draws its quantities period by period, one curve per case (how a
/// case approached its steady state), unless an axis has that name.
pub const PERIOD_X: &str = "period";

/// A figure: `y` quantities against `x` (an axis, a quantity or [`PERIOD_X`]), one curve per
/// value of `series` (an axis), over the cases whose axis labels match `filter`.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// File stem in `figures/`.
    pub name: String,
    /// Caption.
    pub title: String,
    /// Axis name, quantity or [`PERIOD_X`].
    pub x: String,
    /// `x` is [`PERIOD_X`] (and no axis has that name): one curve per case, period by period.
    pub by_period: bool,
    /// Quantities.
    pub y: Vec<String>,
    /// Axis whose values are the curves.
    pub series: Option<String>,
    /// Axis name → labels a case must have.
    pub filter: Vec<(String, Vec<String>)>,
    /// Axis titles (defaults: the axis label or quantity with its unit).
    pub x_label: Option<String>,
    /// See `x_label`.
    pub y_label: Option<String>,
}

/// Where the base spec comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum Base {
    /// A spec file (absolute, or relative to the working directory).
    Path(PathBuf),
    /// The `[base]` table, as TOML text.
    Inline(String),
}

/// A loaded study file.
#[derive(Debug, Clone, PartialEq)]
pub struct Study {
    /// The file it came from.
    pub path: PathBuf,
    /// Name (default: the file stem).
    pub name: String,
    /// One line for humans.
    pub description: String,
    /// The base spec.
    pub base: Base,
    /// Resolution given in the file.
    pub resolution: Option<Resolution>,
    /// `run.periods` of every case, if given.
    pub periods: Option<f64>,
    /// `--set` overrides of every case, before the axes.
    pub set: Vec<String>,
    /// Quantities of `results.csv` (defaults to all of [`QUANTITIES`]).
    pub quantities: Vec<String>,
    /// Checkpoint interval in periods.
    pub checkpoint_every: f64,
    /// One vorticity picture per case, of its last step ([`crate::picture`]).
    pub vorticity: bool,
    /// The axes.
    pub axes: Vec<Axis>,
    /// Combinations left out: axis name → labels (a case matching every entry is dropped).
    pub exclude: Vec<Vec<(String, Vec<String>)>>,
    /// Figures.
    pub figures: Vec<Figure>,
}

/// One case of a study.
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    /// Directory name under `cases/`, from the axis labels.
    pub id: String,
    /// Per axis, the point's index.
    pub point: Vec<usize>,
    /// The axis overrides, `key=value`.
    pub sets: Vec<String>,
}

/// A value as `--set` text (TOML).
pub fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(f) => format!("{f:?}"),
        other => other.to_string(),
    }
}

/// A value as a short label for ids and legends: numbers in their shortest form, strings
/// bare, arrays joined with `x`.
fn value_label(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(f) => format!("{f}"),
        toml::Value::Integer(n) => n.to_string(),
        toml::Value::String(s) => s.clone(),
        toml::Value::Boolean(b) => b.to_string(),
        toml::Value::Array(a) => a.iter().map(value_label).collect::<Vec<_>>().join("x"),
        other => other.to_string(),
    }
}

/// Characters a case id keeps; others become `_`.
fn id_safe(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._+-=".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// start, start + step, … up to stop (included when it lands within 1e-9 steps), each
/// rounded to 12 significant digits so 0.6 + 0.2 reads 0.8.
fn range(start: f64, stop: f64, step: f64) -> Vec<f64> {
    let n = ((stop - start) / step + 1e-9).floor();
    if !(n.is_finite() && n >= 0.0) || n > 1e6 {
        return Vec::new();
    }
    (0..=n as usize)
        .map(|i| {
            let v = start + i as f64 * step;
            format!("{v:.12e}").parse().unwrap_or(v)
        })
        .collect()
}

impl Study {
    /// Reads and checks `path` (the swept keys are checked later, by [`super::plan`], which
    /// needs the base spec).
    pub fn load(path: &Path) -> Result<Study, StudyFileError> {
        let text = std::fs::read_to_string(path).map_err(|source| StudyFileError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Study::parse(&text, path)
    }

    /// Parses `text`, named `path` in messages; relative paths in it are relative to `path`'s
    /// folder.
    pub fn parse(text: &str, path: &Path) -> Result<Study, StudyFileError> {
        let err = |key: &str, message: String| StudyFileError::Key {
            path: path.to_path_buf(),
            key: key.to_string(),
            message,
        };
        let table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
            err("(file)", format!("not valid TOML: {}", e.message()))
        })?;
        let raw: Raw =
            serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
                let key = e.path().to_string();
                err(
                    if key == "." { "(file)" } else { &key },
                    e.inner().to_string(),
                )
            })?;
        let s = raw.study;
        let base = match (s.base, raw.base) {
            (Some(_), Some(_)) => {
                return Err(err(
                    "study.base",
                    "give a base spec file or an inline [base] table, not both".into(),
                ))
            }
            (None, None) => return Err(err(
                "study.base",
                "missing: give a spec file (study.base = \"FILE.toml\") or an inline [base] table"
                    .into(),
            )),
            (Some(p), None) => {
                let p = if p.is_relative() {
                    path.parent().unwrap_or(Path::new(".")).join(p)
                } else {
                    p
                };
                if !p.is_file() {
                    return Err(err(
                        "study.base",
                        format!("{}: no such spec file", p.display()),
                    ));
                }
                Base::Path(p)
            }
            (None, Some(t)) => {
                Base::Inline(toml::to_string(&t).map_err(|e| err("base", e.to_string()))?)
            }
        };
        if let Some(p) = s.periods {
            if !(p.is_finite() && p > 0.0) {
                return Err(err("study.periods", format!("must be > 0, got {p}")));
            }
        }
        let checkpoint_every = s.checkpoint_every.unwrap_or(1.0);
        if !(checkpoint_every.is_finite() && checkpoint_every > 0.0) {
            return Err(err(
                "study.checkpoint_every",
                format!("must be > 0 periods, got {checkpoint_every}"),
            ));
        }
        let quantities = match s.quantities {
            None => QUANTITIES.iter().map(|q| q.to_string()).collect(),
            Some(q) => {
                if q.is_empty() {
                    return Err(err("study.quantities", "is empty".into()));
                }
                for (i, name) in q.iter().enumerate() {
                    if !QUANTITIES.contains(&name.as_str()) {
                        return Err(err(
                            &format!("study.quantities[{i}]"),
                            format!(
                                "unknown quantity {name:?}; known: {}",
                                QUANTITIES.join(", ")
                            ),
                        ));
                    }
                }
                q
            }
        };
        let mut axes: Vec<Axis> = Vec::new();
        for (i, a) in raw.axis.into_iter().enumerate() {
            let at = |k: &str| format!("axis[{i}].{k}");
            if a.name.is_empty()
                || !a
                    .name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_')
            {
                return Err(err(
                    &at("name"),
                    format!("{:?}: use letters, digits and _", a.name),
                ));
            }
            if axes.iter().any(|b| b.name == a.name) {
                return Err(err(&at("name"), format!("{:?} names two axes", a.name)));
            }
            let keys = match (a.key, a.keys) {
                (Some(k), None) => vec![k],
                (None, Some(k)) if !k.is_empty() => k,
                (None, Some(_)) => return Err(err(&at("keys"), "is empty".into())),
                (Some(_), Some(_)) => {
                    return Err(err(&at("key"), "give key or keys, not both".into()))
                }
                (None, None) => {
                    return Err(err(
                        &at("key"),
                        format!("axis {:?} sweeps no spec key", a.name),
                    ))
                }
            };
            for (k, key) in keys.iter().enumerate() {
                if shared::spec::parse_override(&format!("{key}=0")).is_err() {
                    return Err(err(
                        &format!(
                            "axis[{i}].key{}",
                            if keys.len() > 1 {
                                format!("s[{k}]")
                            } else {
                                String::new()
                            }
                        ),
                        format!("{key:?} is not a spec key (section.name)"),
                    ));
                }
            }
            let lockstep = keys.len() > 1;
            let values: Vec<Vec<toml::Value>> = match (a.values, a.start, a.stop, a.step) {
                (Some(v), None, None, None) => {
                    let mut rows = Vec::new();
                    for (j, v) in v.into_iter().enumerate() {
                        if lockstep {
                            match v {
                                toml::Value::Array(row) if row.len() == keys.len() => {
                                    rows.push(row)
                                }
                                _ => {
                                    return Err(err(
                                        &format!("axis[{i}].values[{j}]"),
                                        format!(
                                            "must list one value per key ({})",
                                            keys.join(", ")
                                        ),
                                    ))
                                }
                            }
                        } else {
                            rows.push(vec![v]);
                        }
                    }
                    rows
                }
                (None, Some(start), Some(stop), Some(step)) if !lockstep => {
                    if !(step.is_finite() && step > 0.0 && start.is_finite() && stop.is_finite()) {
                        return Err(err(
                            &at("step"),
                            format!("start/stop/step must be finite with step > 0, got {start}/{stop}/{step}"),
                        ));
                    }
                    range(start, stop, step)
                        .into_iter()
                        .map(|v| vec![toml::Value::Float(v)])
                        .collect()
                }
                (None, ..) if lockstep => {
                    return Err(err(
                        &at("values"),
                        "an axis of several keys needs values".into(),
                    ))
                }
                _ => {
                    return Err(err(
                        &at("values"),
                        format!("axis {:?}: give values, or start, stop and step", a.name),
                    ))
                }
            };
            if values.is_empty() {
                return Err(err(
                    &at("values"),
                    format!("axis {:?} ({}) has no values", a.name, keys.join(", ")),
                ));
            }
            let labels = match a.labels {
                Some(l) if l.len() == values.len() => l,
                Some(l) => {
                    return Err(err(
                        &at("labels"),
                        format!("{} labels for {} values", l.len(), values.len()),
                    ))
                }
                None => values.iter().map(|row| value_label(&row[0])).collect(),
            };
            for (j, l) in labels.iter().enumerate() {
                if labels[..j].contains(l) {
                    return Err(err(
                        &at("values"),
                        format!("axis {:?}: two points read {l:?}", a.name),
                    ));
                }
            }
            axes.push(Axis {
                label: a.label.unwrap_or_else(|| a.name.clone()),
                name: a.name,
                keys,
                values,
                labels,
            });
        }
        let names_of =
            |t: &toml::Table, key: &str| -> Result<Vec<(String, Vec<String>)>, StudyFileError> {
                let mut out = Vec::new();
                for (name, v) in t {
                    let Some(axis) = axes.iter().find(|a| &a.name == name) else {
                        return Err(err(
                            &format!("{key}.{name}"),
                            format!("no axis is named {name:?}"),
                        ));
                    };
                    let wanted: Vec<String> = match v {
                        toml::Value::Array(a) => a.iter().map(value_label).collect(),
                        v => vec![value_label(v)],
                    };
                    for w in &wanted {
                        if !axis.labels.contains(w) {
                            return Err(err(
                                &format!("{key}.{name}"),
                                format!(
                                    "axis {name:?} has no point {w:?} (it has {})",
                                    axis.labels.join(", ")
                                ),
                            ));
                        }
                    }
                    out.push((name.clone(), wanted));
                }
                Ok(out)
            };
        let mut exclude = Vec::new();
        for (i, t) in raw.exclude.iter().enumerate() {
            exclude.push(names_of(t, &format!("exclude[{i}]"))?);
        }
        let mut figures: Vec<Figure> = Vec::new();
        for (i, f) in raw.figure.into_iter().enumerate() {
            let at = |k: &str| format!("figure[{i}].{k}");
            if f.name.is_empty()
                || !f
                    .name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c))
            {
                return Err(err(
                    &at("name"),
                    format!("{:?}: use letters, digits, _ - .", f.name),
                ));
            }
            if figures.iter().any(|g| g.name == f.name) {
                return Err(err(&at("name"), format!("{:?} names two figures", f.name)));
            }
            let is_axis = |n: &str| axes.iter().any(|a| a.name == n);
            let is_quantity = |n: &str| QUANTITIES.contains(&n);
            let by_period = f.x == PERIOD_X && !is_axis(&f.x);
            if !by_period && !is_axis(&f.x) && !is_quantity(&f.x) {
                return Err(err(
                    &at("x"),
                    format!("{:?} is neither an axis, a quantity nor {PERIOD_X:?}", f.x),
                ));
            }
            if by_period && f.series.is_some() {
                return Err(err(
                    &at("series"),
                    format!(
                        "a figure over x = {PERIOD_X:?} draws one curve per case: choose \
                         the cases with `where`"
                    ),
                ));
            }
            if let Some(a) = axes.iter().find(|a| a.name == f.x) {
                if (0..a.values.len()).any(|j| a.number(j).is_none()) {
                    return Err(err(&at("x"), format!("axis {:?} is not numeric", f.x)));
                }
            }
            let y = match f.y {
                OneOrMany::One(y) => vec![y],
                OneOrMany::Many(y) => y,
            };
            if y.is_empty() {
                return Err(err(&at("y"), "is empty".into()));
            }
            for (k, q) in y.iter().enumerate() {
                if !is_quantity(q) {
                    return Err(err(
                        &format!("figure[{i}].y[{k}]"),
                        format!("unknown quantity {q:?}"),
                    ));
                }
            }
            if let Some(s) = &f.series {
                if !is_axis(s) {
                    return Err(err(&at("series"), format!("no axis is named {s:?}")));
                }
            }
            figures.push(Figure {
                title: f.title.unwrap_or_else(|| f.name.clone()),
                name: f.name,
                x: f.x,
                by_period,
                y,
                series: f.series,
                filter: names_of(&f.filter, &at("where"))?,
                x_label: f.x_label,
                y_label: f.y_label,
            });
        }
        let name = s.name.unwrap_or_else(|| {
            path.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "study".into())
        });
        Ok(Study {
            path: path.to_path_buf(),
            name,
            description: s.description.unwrap_or_default(),
            base,
            resolution: s.resolution,
            periods: s.periods,
            set: s.set,
            quantities,
            checkpoint_every,
            vorticity: s.vorticity,
            axes,
            exclude,
            figures,
        })
    }

    /// Every case: the product of the axes in file order (the last axis fastest), less the
    /// excluded combinations. One case `base` without axes.
    pub fn cases(&self) -> Vec<Case> {
        let mut points: Vec<Vec<usize>> = vec![Vec::new()];
        for a in &self.axes {
            points = points
                .into_iter()
                .flat_map(|p| {
                    (0..a.values.len()).map(move |j| {
                        let mut q = p.clone();
                        q.push(j);
                        q
                    })
                })
                .collect();
        }
        points
            .into_iter()
            .filter(|p| !self.exclude.iter().any(|rule| self.matches(p, rule)))
            .map(|p| {
                let id = if self.axes.is_empty() {
                    "base".to_string()
                } else {
                    self.axes
                        .iter()
                        .zip(&p)
                        .map(|(a, &j)| id_safe(&format!("{}={}", a.name, a.labels[j])))
                        .collect::<Vec<_>>()
                        .join(",")
                };
                let sets = self
                    .axes
                    .iter()
                    .zip(&p)
                    .flat_map(|(a, &j)| {
                        a.keys
                            .iter()
                            .zip(&a.values[j])
                            .map(|(k, v)| format!("{k}={}", value_text(v)))
                    })
                    .collect();
                Case { id, point: p, sets }
            })
            .collect()
    }

    /// Whether the case at `point` has, for every axis in `rule`, one of its labels.
    pub fn matches(&self, point: &[usize], rule: &[(String, Vec<String>)]) -> bool {
        rule.iter().all(|(name, labels)| {
            self.axes
                .iter()
                .position(|a| &a.name == name)
                .is_some_and(|k| labels.contains(&self.axes[k].labels[point[k]]))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Study, StudyFileError> {
        Study::parse(text, Path::new("t.toml"))
    }

    const HEAD: &str =
        "[study]\nperiods = 2\n[base]\nswimmer = { mass_ratio = 1.0, frequency_ratio = 1.1 }\n";

    #[test]
    fn axes_expand_to_named_cases() {
        let s = parse(&format!(
            "{HEAD}[[axis]]\nname = \"T\"\nkey = \"swimmer.mass_ratio\"\nvalues = [0.5, 1.0]\n\
             [[axis]]\nname = \"phi\"\nkey = \"swimmer.frequency_ratio\"\nstart = 0.6\nstop = 1.0\nstep = 0.2\n\
             [[exclude]]\nT = 0.5\nphi = [0.6, 0.8]\n"
        ))
        .unwrap();
        let ids: Vec<String> = s.cases().into_iter().map(|c| c.id).collect();
        assert_eq!(
            ids,
            ["T=0.5,phi=1", "T=1,phi=0.6", "T=1,phi=0.8", "T=1,phi=1"]
        );
        assert_eq!(
            s.cases()[2].sets,
            ["swimmer.mass_ratio=1.0", "swimmer.frequency_ratio=0.8"]
        );
    }

    #[test]
    fn lockstep_axes_take_rows() {
        let s = parse(&format!(
            "{HEAD}[[axis]]\nname = \"edge\"\nkeys = [\"actuation.leading_edge\", \"fluid.coarse_cells\"]\n\
             values = [[\"free\", [400, 150, 200]], [\"held\", [200, 150, 200]]]\n"
        ))
        .unwrap();
        let c = s.cases();
        assert_eq!(c[1].id, "edge=held");
        assert_eq!(
            c[1].sets,
            [
                "actuation.leading_edge=\"held\"",
                "fluid.coarse_cells=[200, 150, 200]"
            ]
        );
    }

    /// Each mistake is named by its key.
    #[test]
    fn bad_files_name_the_key() {
        let cases = [
            ("[study]\nperods = 2\n[base]\n", "study.perods"),
            (&format!("{HEAD}[[axis]]\nname = \"a\"\nkey = \"swimmer.mass_ratio\"\nvalues = []\n"), "axis[0].values"),
            (&format!("{HEAD}[[axis]]\nname = \"a\"\nkey = \"swimmer.mass_ratio\"\nstart = 2.0\nstop = 1.0\nstep = 0.1\n"), "axis[0].values"),
            (&format!("{HEAD}[[axis]]\nname = \"a\"\nkey = \"mass_ratio\"\nvalues = [1]\n"), "axis[0].key"),
            (&format!("{HEAD}[[axis]]\nname = \"a\"\nkey = \"swimmer.mass_ratio\"\nvalues = [1.0]\nfoo = 1\n"), "axis[0].foo"),
            (&format!("{HEAD}[[figure]]\nname = \"f\"\nx = \"nope\"\ny = \"U_over_U0\"\n"), "figure[0].x"),
            (&format!("{HEAD}[[axis]]\nname = \"a\"\nkey = \"swimmer.mass_ratio\"\nvalues = [1.0]\n[[figure]]\nname = \"f\"\nx = \"period\"\ny = \"U_over_U0\"\nseries = \"a\"\n"), "figure[0].series"),
            ("[study]\nperiods = 2\nquantities = [\"speed\"]\n[base]\n", "study.quantities[0]"),
            ("[study]\nperiods = 2\n", "study.base"),
        ];
        for (text, key) in cases {
            let e = parse(text).unwrap_err().to_string();
            assert!(e.starts_with(&format!("t.toml: {key}: ")), "{key}: {e}");
        }
    }
}
