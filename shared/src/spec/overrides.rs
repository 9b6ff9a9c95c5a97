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

/// Pairs of keys of which a spec gives exactly one. An override of one member removes the
/// other from the tree, so `--set swimmer.bending_rigidity=…` works on a file (or the built-in
/// default) that gives `frequency_ratio`: the command line wins over the file.
pub const EXCLUSIVE_KEYS: &[(&str, &str, &str)] = &[
    ("swimmer", "mass_ratio", "areal_density"),
    ("swimmer", "frequency_ratio", "bending_rigidity"),
];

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
        let name = path[path.len() - 1].as_str();
        if let [section, _] = path.as_slice() {
            for &(sec, a, b) in EXCLUSIVE_KEYS {
                if sec == section && (name == a || name == b) {
                    table.remove(if name == a { b } else { a });
                }
            }
        }
        table.insert(name.to_string(), value);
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
    fn an_override_replaces_its_exclusive_partner() {
        let mut t: Table = "[swimmer]\nfrequency_ratio = 1.1\nmass_ratio = 1.0\n"
            .parse()
            .unwrap();
        apply_overrides(&mut t, &["swimmer.bending_rigidity=1e4".into()]).unwrap();
        let sw = t["swimmer"].as_table().unwrap();
        assert!(sw.get("frequency_ratio").is_none());
        assert_eq!(sw["bending_rigidity"].as_float(), Some(1e4));
        assert_eq!(sw["mass_ratio"].as_float(), Some(1.0));
    }

    #[test]
    fn malformed_overrides_are_refused() {
        for bad in ["swimmer", "aspect_ratio=2", "swimmer.=1", "swimmer.length="] {
            let err = parse_override(bad).unwrap_err().to_string();
            assert!(err.starts_with(&format!("--set {bad}:")), "{err}");
        }
    }
}
