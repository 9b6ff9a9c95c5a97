//! `--set key=value` overrides, applied to the parsed TOML tree before it is turned into a
//! [`Spec`](super::Spec), so an override is checked exactly like the same key in the file.
//!
//! The value is read as a TOML value (`5`, `2.5`, `"trapezoid"`, `[200, 100, 150]`); a bare
//! word that is not valid TOML (`trapezoid`) is taken as a string, so shells need no quoting.

use super::SpecError;
use toml::{Table, Value};

/// Splits `key=value` and parses the value.
pub fn parse_override(arg: &str) -> Result<(Vec<String>, Value), SpecError> {
    let bad = |reason: &str| SpecError::Override {
        arg: arg.to_string(),
        reason: reason.to_string(),
    };
    let (key, raw) = arg
        .split_once('=')
        .ok_or_else(|| bad("expected key=value, e.g. swimmer.taper_ratio=5"))?;
    let key = key.trim();
    let path: Vec<String> = key.split('.').map(|p| p.trim().to_string()).collect();
    if path.len() < 2 || path.iter().any(|p| p.is_empty()) {
        return Err(bad(
            "the key must be section.name, e.g. swimmer.aspect_ratio",
        ));
    }
    let raw = raw.trim();
    if raw.is_empty() {
        return Err(bad("the value is empty"));
    }
    let value = match format!("v = {raw}").parse::<Table>() {
        Ok(mut t) => t
            .remove("v")
            .expect("the table has the key it was parsed with"),
        Err(_) => Value::String(raw.to_string()),
    };
    Ok((path, value))
}

/// Applies each `key=value` to `root`, creating sections as needed. Unknown keys are not
/// detected here but by deserialisation, which refuses them with the dotted key in the message.
pub fn apply_overrides(root: &mut Table, args: &[String]) -> Result<(), SpecError> {
    for arg in args {
        let (path, value) = parse_override(arg)?;
        let mut table = &mut *root;
        for part in &path[..path.len() - 1] {
            let entry = table
                .entry(part.clone())
                .or_insert_with(|| Value::Table(Table::new()));
            table = match entry {
                Value::Table(t) => t,
                _ => {
                    return Err(SpecError::Override {
                        arg: arg.clone(),
                        reason: format!("`{part}` is a value, not a section"),
                    })
                }
            };
        }
        table.insert(path[path.len() - 1].clone(), value);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_strings_and_arrays_parse() {
        assert_eq!(
            parse_override("swimmer.taper_ratio=5").unwrap().1,
            Value::Integer(5)
        );
        assert_eq!(
            parse_override("swimmer.shape=trapezoid").unwrap().1,
            Value::String("trapezoid".into())
        );
        let (_, v) = parse_override("fluid.fine_cells=[200, 100, 150]").unwrap();
        assert_eq!(v.as_array().unwrap().len(), 3);
    }

    #[test]
    fn malformed_overrides_are_refused() {
        for bad in ["swimmer", "aspect_ratio=2", "swimmer.=1", "swimmer.length="] {
            let err = parse_override(bad).unwrap_err().to_string();
            assert!(err.starts_with(&format!("--set {bad}:")), "{err}");
        }
    }
}
