//! The order of `runs`' rows: `--sort`'s keys (comma-separated columns, a leading '-'
//! descending, a column named in either system of units), a row without a key's value
//! last.

use super::filter::Value;
use std::cmp::Ordering;

/// A sort key that is no column.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("--sort {key}: no such column ({})", known.join(", "))]
pub struct UnknownColumn {
    pub key: String,
    pub known: Vec<String>,
}

/// The keys of `text` (`col,-col`) as (column, descending), each one of `names`.
pub fn keys(text: &str, names: &[String]) -> Result<Vec<(String, bool)>, UnknownColumn> {
    text.split(',')
        .map(|k| k.trim())
        .filter(|k| !k.is_empty())
        .map(|k| match k.strip_prefix('-') {
            Some(k) => (k.to_string(), true),
            None => (k.to_string(), false),
        })
        .map(|(k, d)| match crate::units::System::si_column(&k) {
            si if names.contains(&si) => Ok((si, d)),
            _ if names.contains(&k) => Ok((k, d)),
            _ => Err(UnknownColumn {
                key: k,
                known: names.to_vec(),
            }),
        })
        .collect()
}

/// Sorts rows (anything, with its named columns) by `keys`, stably.
pub fn sort<T>(rows: &mut [(T, Vec<(String, Value)>)], keys: &[(String, bool)]) {
    rows.sort_by(|(_, cx), (_, cy)| {
        for (k, desc) in keys {
            let get = |c: &[(String, Value)]| {
                c.iter()
                    .find(|(n, _)| n == k)
                    .map(|(_, v)| v.clone())
                    .unwrap_or(Value::Missing)
            };
            // A missing value goes last whichever the direction.
            let o = match (get(cx), get(cy)) {
                (Value::Num(a), Value::Num(b)) if *desc => b.total_cmp(&a),
                (Value::Num(a), Value::Num(b)) => a.total_cmp(&b),
                (Value::Text(a), Value::Text(b)) if *desc => b.cmp(&a),
                (Value::Text(a), Value::Text(b)) => a.cmp(&b),
                (Value::Missing, Value::Missing) => Ordering::Equal,
                (Value::Missing, _) => Ordering::Greater,
                (_, Value::Missing) => Ordering::Less,
                _ => Ordering::Equal,
            };
            if o != Ordering::Equal {
                return o;
            }
        }
        Ordering::Equal
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_sort_by_their_keys_descending_with_a_minus_and_missing_values_last() {
        let names: Vec<String> = ["a_n", "b"].map(String::from).to_vec();
        let row = |i: u32, a: Option<f64>, b: &str| {
            let mut c = vec![("b".to_string(), Value::Text(b.into()))];
            if let Some(a) = a {
                c.push(("a_n".to_string(), Value::Num(a)));
            }
            (i, c)
        };
        let mut rows = vec![
            row(0, Some(1.0), "x"),
            row(1, None, "y"),
            row(2, Some(3.0), "x"),
        ];
        sort(&mut rows, &keys("-a_lbf", &names).unwrap());
        assert_eq!(rows.iter().map(|r| r.0).collect::<Vec<_>>(), [2, 0, 1]);
        sort(&mut rows, &keys("b, a_n", &names).unwrap());
        assert_eq!(rows.iter().map(|r| r.0).collect::<Vec<_>>(), [0, 2, 1]);
        assert_eq!(keys("c", &names).unwrap_err().key, "c");
    }
}
