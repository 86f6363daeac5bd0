//! `canopy.kind`: a canopy type's coefficients, shape and mass distribution, each with
//! its source (the data files in `kinds/`, docs/canopies.md), laid under the input's own
//! `[canopy]` values: whatever the input gives wins. `canopy.mass` (one number) splits
//! into cloth, radial and skirt masses as the kind splits it.

use super::source::Source;
use super::ConfigError;

/// The known kinds and their data.
const KINDS: [(&str, &str); 2] = [
    ("conical_ribbon", include_str!("kinds/conical_ribbon.toml")),
    ("flat_circular", include_str!("kinds/flat_circular.toml")),
];

/// The names of the known kinds.
pub fn names() -> Vec<&'static str> {
    KINDS.iter().map(|k| k.0).collect()
}

/// The input's table with its canopy kind's values under its own (unchanged without a
/// kind).
pub fn with_kind(src: &Source) -> Result<toml::Table, ConfigError> {
    let mut table = src.table.clone();
    let Some(toml::Value::Table(canopy)) = table.get_mut("canopy") else {
        return Ok(table);
    };
    let kind = match canopy.get("kind") {
        None => None,
        Some(toml::Value::String(s)) => Some(s.clone()),
        Some(_) => return Err(src.error("canopy.kind", "expected a kind's name (text)")),
    };
    let Some(kind) = kind else {
        if canopy.contains_key("mass") {
            return Err(src.error(
                "canopy.mass",
                format!(
                    "splits into cloth, radial and skirt masses as the canopy's kind splits it: give canopy.kind ({}), or cloth_mass, radial_mass and skirt_mass",
                    names().join(", ")
                ),
            ));
        }
        return Ok(table);
    };
    let Some((_, text)) = KINDS.iter().find(|k| k.0 == kind) else {
        return Err(src.error(
            "canopy.kind",
            format!("unknown kind '{kind}' (known: {})", names().join(", ")),
        ));
    };
    // The data files are part of the program: a parse failure is a defect, caught by
    // the tests that read every kind.
    let data: toml::Table = text.parse().map_err(|e| {
        src.error(
            "canopy.kind",
            format!("the kind's data does not parse: {e}"),
        )
    })?;
    if let Some(toml::Value::Table(defaults)) = data.get("canopy") {
        merge_under(canopy, defaults);
    }
    if let Some(mass) = canopy.get("mass").cloned() {
        let parts = ["cloth_mass", "radial_mass", "skirt_mass"];
        if let Some(given) = parts.iter().find(|p| canopy.contains_key(**p)) {
            return Err(src.error(
                "canopy.mass",
                format!("is split by the kind into {}: leave out canopy.{given} (or give all three, not the total)", parts.join(", ")),
            ));
        }
        let kg = mass_kg(&mass)
            .ok_or_else(|| src.error("canopy.mass", "expected a mass (e.g. \"0.4 kg\")"))?;
        if !(kg > 0.0) {
            return Err(src.error("canopy.mass", format!("must be positive (got {kg} kg)")));
        }
        let split = |key: &str| {
            data.get("split")
                .and_then(|s| s.get(key))
                .and_then(|v| v.as_float())
                .unwrap_or(0.0)
        };
        for (part, key) in parts.iter().zip(["cloth", "radial", "skirt"]) {
            canopy.insert(
                part.to_string(),
                toml::Value::String(format!("{} kg", kg * split(key))),
            );
        }
    }
    Ok(table)
}

/// Inserts every key of `defaults` missing from `into`, table by table.
fn merge_under(into: &mut toml::Table, defaults: &toml::Table) {
    for (k, v) in defaults {
        match (into.get_mut(k), v) {
            (Some(toml::Value::Table(mine)), toml::Value::Table(theirs)) => {
                merge_under(mine, theirs)
            }
            (Some(_), _) => {}
            (None, _) => {
                into.insert(k.clone(), v.clone());
            }
        }
    }
}

/// A mass value as the input reads it (a quantity with its unit, or a plain number of
/// kilograms).
fn mass_kg(v: &toml::Value) -> Option<f64> {
    use serde::Deserialize;
    super::quantity::Mass::deserialize(v.clone())
        .ok()
        .map(|m| m.si())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kind_parses_and_splits_its_mass_whole() {
        for (name, text) in KINDS {
            let t: toml::Table = text.parse().unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(t.get("canopy").is_some_and(|c| c.is_table()), "{name}");
            let s = t["split"].as_table().unwrap();
            let sum: f64 = ["cloth", "radial", "skirt"]
                .iter()
                .map(|k| s[*k].as_float().unwrap())
                .sum();
            assert!((sum - 1.0).abs() < 1e-3, "{name}: {sum}");
        }
    }
}
