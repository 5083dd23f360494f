//! `--set section.key=value`: command-line overrides of case keys.

use super::CaseError;

/// Sets `section.key` in the case table from a `section.key=value` argument.
///
/// The value is read as a TOML value (`2.9`, `true`, `"text"`); anything that is not
/// valid TOML is taken as a bare string, so `--set collisions.scheme=event-driven`
/// works without quotes. Types and key names are checked later, with the rest of
/// the case.
pub fn apply_override(table: &mut toml::Table, argument: &str) -> Result<(), CaseError> {
    let fail = |reason: &str| CaseError::Override {
        argument: argument.to_string(),
        reason: reason.to_string(),
    };
    let (path, raw) = argument
        .split_once('=')
        .ok_or_else(|| fail("expected section.key=value"))?;
    let (section, key) = path
        .trim()
        .split_once('.')
        .ok_or_else(|| fail("expected section.key=value, e.g. gas.superficial_velocity=2.1"))?;
    if section.is_empty() || key.is_empty() || key.contains('.') {
        return Err(fail("expected section.key=value with one section and one key"));
    }
    let value = parse_value(raw.trim());
    let entry = table
        .entry(section.to_string())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    let section_table = entry
        .as_table_mut()
        .ok_or_else(|| fail(&format!("`{section}` is not a section")))?;
    section_table.insert(key.to_string(), value);
    Ok(())
}

fn parse_value(raw: &str) -> toml::Value {
    let wrapped = format!("v = {raw}");
    match wrapped.parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(raw.to_string())),
        Err(_) => toml::Value::String(raw.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_strings_and_bare_words_are_read() {
        let mut t = toml::Table::new();
        apply_override(&mut t, "gas.superficial_velocity=2.1").unwrap();
        apply_override(&mut t, "collisions.scheme=event-driven").unwrap();
        apply_override(&mut t, "particles.count = 3600").unwrap();
        assert_eq!(t["gas"]["superficial_velocity"].as_float(), Some(2.1));
        assert_eq!(t["collisions"]["scheme"].as_str(), Some("event-driven"));
        assert_eq!(t["particles"]["count"].as_integer(), Some(3600));
    }

    #[test]
    fn malformed_overrides_are_refused() {
        let mut t = toml::Table::new();
        for bad in ["gas", "gas=1", ".x=1", "a.b.c=1"] {
            assert!(apply_override(&mut t, bad).is_err(), "{bad}");
        }
    }
}
