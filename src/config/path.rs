//! Paths into an input file's table, as `--set`, `fit --free` and `sweep --vary` write
//! them: dotted keys, each optionally indexed into a list (`reefing.stage[0].line_length`,
//! a point of a table `canopy.coefficients.drag[0][1]`), and a scale of a whole table's
//! values written with a trailing `*` (`lines.load_strain*=1.1` multiplies every load
//! of the line's load-strain curve by 1.1 and leaves its strains).

use crate::units::split_number;

/// One step of a path.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Seg {
    Key(String),
    Index(usize),
}

/// A parsed path: its steps, and whether it names the scale of a table (`PATH*`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldPath {
    pub segs: Vec<Seg>,
    pub scale: bool,
}

impl FieldPath {
    /// Reads `a.b[0].c`, `t[0][1]`, `t*`. The error says what was expected.
    pub fn parse(path: &str) -> Result<FieldPath, String> {
        let path = path.trim();
        let (body, scale) = match path.strip_suffix('*') {
            Some(b) => (b.trim_end(), true),
            None => (path, false),
        };
        if body.is_empty() || body.split('.').any(|k| k.trim().is_empty()) {
            return Err("the path must be dotted keys, e.g. bag.response_time".into());
        }
        let mut segs = vec![];
        for k in body.split('.').map(str::trim) {
            let (name, mut rest) = match k.find('[') {
                Some(i) => (&k[..i], &k[i..]),
                None => (k, ""),
            };
            let name = name.trim();
            if name.is_empty() {
                return Err(format!(
                    "bad index in '{k}' (expected name[N], e.g. drag[0][1])"
                ));
            }
            match name.parse::<usize>() {
                // A bare number indexes the list before it (`stage.0.line_length`).
                Ok(i) if rest.is_empty() => segs.push(Seg::Index(i)),
                _ => segs.push(Seg::Key(name.to_string())),
            }
            while !rest.is_empty() {
                let close = rest.find(']').ok_or_else(|| {
                    format!("bad index in '{k}' (expected name[N], e.g. drag[0][1])")
                })?;
                let i = rest[1..close].trim().parse::<usize>().map_err(|_| {
                    format!(
                        "bad index '{}' in '{k}' (expected a whole number from 0, e.g. drag[0][1])",
                        &rest[1..close]
                    )
                })?;
                segs.push(Seg::Index(i));
                rest = &rest[close + 1..];
                if !rest.is_empty() && !rest.starts_with('[') {
                    return Err(format!(
                        "bad index in '{k}' (expected name[N], e.g. drag[0][1])"
                    ));
                }
            }
        }
        if matches!(segs.first(), Some(Seg::Index(_))) {
            return Err("an index must follow a list's name".into());
        }
        Ok(FieldPath { segs, scale })
    }

    /// The path as written, without the scale mark.
    pub fn body(&self) -> String {
        let mut s = String::new();
        for seg in &self.segs {
            match seg {
                Seg::Key(k) => {
                    if !s.is_empty() {
                        s.push('.');
                    }
                    s.push_str(k);
                }
                Seg::Index(i) => s.push_str(&format!("[{i}]")),
            }
        }
        s
    }
}

/// The value at a path (`a.b[0].c`, `t[0][1]`) of an input's table, if there is one.
pub fn value_at<'a>(src: &'a super::Source, path: &str) -> Option<&'a toml::Value> {
    let fp = FieldPath::parse(path).ok()?;
    get(&src.table, &fp)
}

/// The value at `path` in `table`, if there is one.
pub fn get<'a>(table: &'a toml::Table, path: &FieldPath) -> Option<&'a toml::Value> {
    let Some(Seg::Key(first)) = path.segs.first() else {
        return None;
    };
    let mut v = table.get(first)?;
    for seg in &path.segs[1..] {
        v = match seg {
            Seg::Key(k) => v.as_table()?.get(k)?,
            Seg::Index(i) => v.as_array()?.get(*i)?,
        };
    }
    Some(v)
}

/// Sets `path` in `table` to `value`, creating missing tables on the way (a missing key
/// is left for the input's reader to refuse by name). A list element must exist.
pub fn set(table: &mut toml::Table, path: &FieldPath, value: toml::Value) -> Result<(), String> {
    set_in_table(table, &path.segs, value, "")
}

fn set_in_table(
    t: &mut toml::Table,
    segs: &[Seg],
    value: toml::Value,
    at: &str,
) -> Result<(), String> {
    let Some(Seg::Key(k)) = segs.first() else {
        return Err("an index must follow a list's name".into());
    };
    let here = if at.is_empty() {
        k.clone()
    } else {
        format!("{at}.{k}")
    };
    if segs.len() == 1 {
        t.insert(k.clone(), value);
        return Ok(());
    }
    let entry = t
        .entry(k.clone())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    set_in_value(entry, &segs[1..], value, &here)
}

fn set_in_value(
    v: &mut toml::Value,
    segs: &[Seg],
    value: toml::Value,
    at: &str,
) -> Result<(), String> {
    match &segs[0] {
        Seg::Index(n) => {
            let Some(a) = v.as_array_mut() else {
                return Err(format!("'{at}' is not a list, so it has no element {n}"));
            };
            let len = a.len();
            let Some(el) = a.get_mut(*n) else {
                return Err(format!(
                    "'{at}' has no element {n} (it has {len}: indices 0 to {})",
                    len.saturating_sub(1)
                ));
            };
            if segs.len() == 1 {
                *el = value;
                Ok(())
            } else {
                set_in_value(el, &segs[1..], value, &format!("{at}[{n}]"))
            }
        }
        Seg::Key(_) => match v.as_table_mut() {
            Some(t) => set_in_table(t, segs, value, at),
            None => Err(format!("'{at}' is not a table in the input")),
        },
    }
}

/// `table` (a list of `[x, value]` rows) with every value multiplied by `factor`; the
/// values keep their unit (`"1350 lbf"` x 1.1 is `"1485 lbf"`), the x column is kept.
pub fn scaled(table: &toml::Value, factor: f64, at: &str) -> Result<toml::Value, String> {
    let not_table = || {
        format!(
            "'{at}' is not a table of [x, value] rows, so it has no scale (a scale '{at}*' applies to a table such as lines.load_strain)"
        )
    };
    let rows = table.as_array().ok_or_else(not_table)?;
    if rows.is_empty() {
        return Err(not_table());
    }
    let mut out = vec![];
    for (i, row) in rows.iter().enumerate() {
        let r = row
            .as_array()
            .filter(|r| r.len() == 2)
            .ok_or_else(not_table)?;
        let y = match &r[1] {
            toml::Value::Float(x) => toml::Value::Float(x * factor),
            toml::Value::Integer(x) => toml::Value::Float(*x as f64 * factor),
            toml::Value::String(s) => {
                let (num, unit) = split_number(s);
                let x: f64 = num.trim().parse().map_err(|_| {
                    format!("'{at}[{i}][1]' = \"{s}\" is not a number with a unit, so it cannot be scaled")
                })?;
                let y = x * factor;
                toml::Value::String(if unit.is_empty() {
                    format!("{y:?}")
                } else {
                    format!("{y:?} {unit}")
                })
            }
            _ => return Err(not_table()),
        };
        out.push(toml::Value::Array(vec![r[0].clone(), y]));
    }
    Ok(toml::Value::Array(out))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(text: &str) -> toml::Table {
        text.parse().unwrap()
    }

    #[test]
    fn paths_parse_with_any_number_of_indices() {
        let p = FieldPath::parse("canopy.coefficients.drag[0][1]").unwrap();
        assert_eq!(
            p.segs,
            vec![
                Seg::Key("canopy".into()),
                Seg::Key("coefficients".into()),
                Seg::Key("drag".into()),
                Seg::Index(0),
                Seg::Index(1)
            ]
        );
        assert!(!p.scale);
        assert_eq!(p.body(), "canopy.coefficients.drag[0][1]");
        let s = FieldPath::parse("lines.load_strain*").unwrap();
        assert!(s.scale);
        assert_eq!(s.body(), "lines.load_strain");
        for bad in ["a[x]", "a[0", "a[0]b", "[0]", "a..b", "a[-1]"] {
            assert!(FieldPath::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_point_of_a_table_is_set_and_a_missing_one_named_with_the_size() {
        let mut tab = t("[c]\ndrag = [[\"10 %\", 1.35], [\"30 %\", 1.0]]\n");
        let p = FieldPath::parse("c.drag[1][1]").unwrap();
        set(&mut tab, &p, toml::Value::Float(1.2)).unwrap();
        assert_eq!(get(&tab, &p), Some(&toml::Value::Float(1.2)));
        let e = set(
            &mut tab,
            &FieldPath::parse("c.drag[2][1]").unwrap(),
            toml::Value::Float(1.0),
        )
        .unwrap_err();
        assert!(e.contains("'c.drag' has no element 2 (it has 2"), "{e}");
        let e = set(
            &mut tab,
            &FieldPath::parse("c.drag[0][5]").unwrap(),
            toml::Value::Float(1.0),
        )
        .unwrap_err();
        assert!(e.contains("'c.drag[0]' has no element 5 (it has 2"), "{e}");
    }

    #[test]
    fn a_scale_multiplies_the_values_and_keeps_x_and_units() {
        let tab = t("l = [[0, \"0 lbf\"], [\"5 %\", \"1350 lbf\"], [\"10 %\", 3]]\n");
        let s = scaled(&tab["l"], 1.5, "l").unwrap();
        let rows = s.as_array().unwrap();
        assert_eq!(rows[1][0].as_str(), Some("5 %"));
        assert_eq!(rows[1][1].as_str(), Some("2025.0 lbf"));
        assert_eq!(rows[2][1].as_float(), Some(4.5));
        let e = scaled(&toml::Value::Float(1.0), 2.0, "x").unwrap_err();
        assert!(e.contains("not a table"), "{e}");
    }
}
