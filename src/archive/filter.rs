//! `--where`: a small expression language over an archive's named columns.
//!
//! ```text
//! expr := or ;  or := and ("or" and)* ;  and := not ("and" not)* ;
//! not  := "not" not | "(" expr ")" | column op value
//! op   := < <= > >= == = != ~        (~: contains, case-insensitive)
//! value:= number [unit] | "quoted" | 'quoted' | word
//! ```
//!
//! A number with a unit is converted to the column's unit (the unit its name ends in:
//! `_n` N, `_s` s, `_pa` Pa, `_m_s` m/s; `_g` columns take `g` or no unit), and a unit
//! of another dimension is an error. A row without a value in a column fails every
//! comparison on it. Parsed with `winnow`; errors give the 1-based character position.

use crate::units::parse_quantity;
use winnow::ascii::multispace0;
use winnow::error::{ContextError, ParserError};
use winnow::token::take_while;
use winnow::{Parser, Result as PResult};

/// A cell of a row.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Num(f64),
    Text(String),
    Missing,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Op {
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
    Contains,
}

/// A parsed expression.
#[derive(Debug, Clone, PartialEq)]
pub enum Expr {
    And(Box<Expr>, Box<Expr>),
    Or(Box<Expr>, Box<Expr>),
    Not(Box<Expr>),
    Cmp {
        column: String,
        op: Op,
        /// The value as written (a text column compares with it), its number and unit.
        raw: String,
        num: Option<f64>,
        unit: Option<String>,
        /// 1-based character position of the column and of the value.
        at: usize,
        value_at: usize,
    },
}

/// A bad expression: where (1-based character position) and what.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("--where: at character {position}: {message}")]
pub struct FilterError {
    pub position: usize,
    pub message: String,
}

const KEYWORDS: [&str; 3] = ["and", "or", "not"];

fn word<'i>(i: &mut &'i str) -> PResult<&'i str> {
    take_while(1.., |c: char| {
        !c.is_whitespace() && !matches!(c, '(' | ')' | '<' | '>' | '=' | '!' | '~' | '"' | '\'')
    })
    .parse_next(i)
}

/// The keyword `kw` as a whole word (after spaces); the input is left as it was if not.
fn keyword(i: &mut &str, kw: &str) -> bool {
    let save = *i;
    let _ = multispace0::<_, ContextError>.parse_next(i);
    match word(i) {
        Ok(w) if w.eq_ignore_ascii_case(kw) => true,
        _ => {
            *i = save;
            false
        }
    }
}

struct P<'a> {
    total: usize,
    error: Option<(usize, String)>,
    _src: &'a str,
}

impl P<'_> {
    fn pos(&self, i: &str) -> usize {
        self.total - i.len() + 1
    }

    fn fail<T>(&mut self, i: &str, m: impl Into<String>) -> PResult<T> {
        if self.error.is_none() {
            self.error = Some((self.pos(i), m.into()));
        }
        Err(ContextError::from_input(&i))
    }

    fn or(&mut self, i: &mut &str) -> PResult<Expr> {
        let mut e = self.and(i)?;
        while keyword(i, "or") {
            let r = self.and(i)?;
            e = Expr::Or(Box::new(e), Box::new(r));
        }
        Ok(e)
    }

    fn and(&mut self, i: &mut &str) -> PResult<Expr> {
        let mut e = self.not(i)?;
        while keyword(i, "and") {
            let r = self.not(i)?;
            e = Expr::And(Box::new(e), Box::new(r));
        }
        Ok(e)
    }

    fn not(&mut self, i: &mut &str) -> PResult<Expr> {
        if keyword(i, "not") {
            return Ok(Expr::Not(Box::new(self.not(i)?)));
        }
        let _ = multispace0::<_, ContextError>.parse_next(i);
        if let Some(rest) = i.strip_prefix('(') {
            *i = rest;
            let e = self.or(i)?;
            let _ = multispace0::<_, ContextError>.parse_next(i);
            return match i.strip_prefix(')') {
                Some(rest) => {
                    *i = rest;
                    Ok(e)
                }
                None => self.fail(i, "expected ')'"),
            };
        }
        self.cmp(i)
    }

    fn cmp(&mut self, i: &mut &str) -> PResult<Expr> {
        let _ = multispace0::<_, ContextError>.parse_next(i);
        let at = self.pos(i);
        let column = match word(i) {
            Ok(w) if !KEYWORDS.contains(&w.to_ascii_lowercase().as_str()) => w.to_string(),
            _ => return self.fail(i, "expected a column name"),
        };
        let _ = multispace0::<_, ContextError>.parse_next(i);
        let ops = [
            ("<=", Op::Le),
            (">=", Op::Ge),
            ("!=", Op::Ne),
            ("==", Op::Eq),
            ("<", Op::Lt),
            (">", Op::Gt),
            ("=", Op::Eq),
            ("~", Op::Contains),
        ];
        let Some((text, op)) = ops.iter().find(|(t, _)| i.starts_with(t)) else {
            return self.fail(
                i,
                format!("expected a comparison after '{column}' (< <= > >= == != ~)"),
            );
        };
        *i = &i[text.len()..];
        let _ = multispace0::<_, ContextError>.parse_next(i);
        let value_at = self.pos(i);
        let raw = if let Some(q) = i.chars().next().filter(|c| *c == '"' || *c == '\'') {
            let body = &i[1..];
            match body.find(q) {
                Some(end) => {
                    let s = body[..end].to_string();
                    *i = &body[end + 1..];
                    s
                }
                None => return self.fail(i, "unterminated quote"),
            }
        } else {
            match word(i) {
                Ok(w) => w.to_string(),
                Err(_) => return self.fail(i, format!("expected a value after '{column} {text}'")),
            }
        };
        let num = raw.replace('_', "").parse::<f64>().ok();
        // A unit after a number: the next word, unless it is a keyword or a bracket.
        let mut unit = None;
        if num.is_some() {
            let save = *i;
            let _ = multispace0::<_, ContextError>.parse_next(i);
            // Only a word that reads as a unit ("kN", "ms", "g"): anything else is left
            // for the next token (a misspelt keyword is then named where it stands).
            match word(i) {
                Ok(w)
                    if !KEYWORDS.contains(&w.to_ascii_lowercase().as_str())
                        && (w == "g" || parse_quantity(&format!("1 {w}")).is_ok()) =>
                {
                    unit = Some(w.to_string())
                }
                _ => *i = save,
            }
        }
        Ok(Expr::Cmp {
            column,
            op: *op,
            raw,
            num,
            unit,
            at,
            value_at,
        })
    }
}

/// Parses an expression.
pub fn parse(text: &str) -> Result<Expr, FilterError> {
    let mut p = P {
        total: text.len(),
        error: None,
        _src: text,
    };
    let mut i = text;
    let r = p.or(&mut i);
    let _ = multispace0::<_, ContextError>.parse_next(&mut i);
    match (r, p.error) {
        (Ok(e), _) if i.is_empty() => Ok(e),
        (Ok(_), _) => Err(FilterError {
            position: text.len() - i.len() + 1,
            message: format!(
                "unexpected '{}' (expected 'and', 'or' or the end)",
                i.chars().take(12).collect::<String>()
            ),
        }),
        (Err(_), Some((position, message))) => Err(FilterError { position, message }),
        (Err(_), None) => Err(FilterError {
            position: text.len() - i.len() + 1,
            message: "cannot be read".into(),
        }),
    }
}

/// The unit a column's values are in, from its name (None: a plain number).
pub fn column_unit(name: &str) -> Option<&'static str> {
    [
        ("_m_s", "m/s"),
        ("_n", "N"),
        ("_pa", "Pa"),
        ("_s", "s"),
        ("_g", "g"),
    ]
    .iter()
    .find(|(s, _)| name.ends_with(s))
    .map(|(_, u)| *u)
}

/// `e` with the column names `runs` used before it took the sweep's (`figures::renamed`)
/// written as the new ones, where the old is not a column and the new is; a note for each.
/// A column named in US units is its SI column, a bare number in the US unit.
pub fn renamed_columns(e: &mut Expr, known: &[String], notes: &mut Vec<String>) {
    match e {
        Expr::And(a, b) | Expr::Or(a, b) => {
            renamed_columns(a, known, notes);
            renamed_columns(b, known, notes);
        }
        Expr::Not(a) => renamed_columns(a, known, notes),
        Expr::Cmp { column, unit, .. } => {
            if known.contains(column) {
                return;
            }
            // A column named in US units (`snatch_peak_load_lbf`, `--units us`): the SI
            // column, a bare number read in the US unit.
            let si = crate::units::System::si_column(column);
            if si != *column && known.contains(&si) {
                if unit.is_none() {
                    *unit = crate::units::System::Us.column(&si).1.map(|u| u.symbol);
                }
                *column = si;
                return;
            }
            if let Some(new) = crate::figures::renamed(column).filter(|n| known.contains(n)) {
                notes.push(format!(
                    "--where: '{column}' is now '{new}' (the sweep table's name); the old name is read for this release only"
                ));
                *column = new;
            }
        }
    }
}

/// Checks `e` against the columns (`sample` gives each column's kind): unknown
/// columns, a text value for a number column, a unit of the wrong dimension. Returns
/// the expression with every number in its column's unit.
pub fn check(e: &Expr, sample: &[(String, Value)], known: &[String]) -> Result<Expr, FilterError> {
    Ok(match e {
        Expr::And(a, b) => Expr::And(
            Box::new(check(a, sample, known)?),
            Box::new(check(b, sample, known)?),
        ),
        Expr::Or(a, b) => Expr::Or(
            Box::new(check(a, sample, known)?),
            Box::new(check(b, sample, known)?),
        ),
        Expr::Not(a) => Expr::Not(Box::new(check(a, sample, known)?)),
        Expr::Cmp {
            column,
            op,
            raw,
            num,
            unit,
            at,
            value_at,
        } => {
            if !known.contains(column) {
                let near = known
                    .iter()
                    .find(|k| strsim::levenshtein(k, column) <= 2)
                    .map_or(String::new(), |k| format!(" (did you mean '{k}'?)"));
                return Err(FilterError {
                    position: *at,
                    message: format!(
                        "no column '{column}'{near}; the columns: {}",
                        known.join(", ")
                    ),
                });
            }
            let numeric = sample
                .iter()
                .find(|(k, _)| k == column)
                .is_some_and(|(_, v)| matches!(v, Value::Num(_)))
                || column_unit(column).is_some();
            let mut n = *num;
            if numeric && *op != Op::Contains {
                let Some(v) = *num else {
                    return Err(FilterError {
                        position: *value_at,
                        message: format!("'{column}' holds numbers; '{raw}' is not one"),
                    });
                };
                if let Some(u) = unit {
                    let want = column_unit(column);
                    n = Some(match want {
                        Some("g") => {
                            if u != "g" {
                                return Err(FilterError {
                                    position: *value_at,
                                    message: format!("'{column}' is in g; '{u}' is not"),
                                });
                            }
                            v
                        }
                        Some(w) => {
                            let q =
                                parse_quantity(&format!("{v} {u}")).map_err(|e| FilterError {
                                    position: *value_at,
                                    message: e.to_string(),
                                })?;
                            let one = parse_quantity(&format!("1 {w}")).expect("a column's unit");
                            if q.dim != one.dim {
                                return Err(FilterError {
                                    position: *value_at,
                                    message: format!(
                                        "'{column}' is in {w}; '{v} {u}' is not of that dimension"
                                    ),
                                });
                            }
                            q.si / one.si
                        }
                        None => {
                            return Err(FilterError {
                                position: *value_at,
                                message: format!(
                                    "'{column}' has no unit; '{u}' cannot be converted"
                                ),
                            })
                        }
                    });
                }
            }
            Expr::Cmp {
                column: column.clone(),
                op: *op,
                raw: raw.clone(),
                num: if numeric { n } else { None },
                unit: unit.clone(),
                at: *at,
                value_at: *value_at,
            }
        }
    })
}

/// Whether a row satisfies a checked expression.
pub fn eval(e: &Expr, row: &[(String, Value)]) -> bool {
    match e {
        Expr::And(a, b) => eval(a, row) && eval(b, row),
        Expr::Or(a, b) => eval(a, row) || eval(b, row),
        Expr::Not(a) => !eval(a, row),
        Expr::Cmp {
            column,
            op,
            raw,
            num,
            unit,
            ..
        } => {
            let Some((_, v)) = row.iter().find(|(k, _)| k == column) else {
                return false;
            };
            let text_of = |v: &Value| match v {
                Value::Num(x) => format!("{x}"),
                Value::Text(t) => t.clone(),
                Value::Missing => String::new(),
            };
            match (v, op) {
                (Value::Missing, _) => false,
                (_, Op::Contains) => {
                    let needle = match unit {
                        Some(u) => format!("{raw} {u}"),
                        None => raw.clone(),
                    };
                    text_of(v).to_lowercase().contains(&needle.to_lowercase())
                }
                (Value::Num(x), _) => {
                    let Some(y) = num else { return false };
                    match op {
                        Op::Lt => x < y,
                        Op::Le => x <= y,
                        Op::Gt => x > y,
                        Op::Ge => x >= y,
                        Op::Eq => x == y,
                        Op::Ne => x != y,
                        Op::Contains => unreachable!("handled above"),
                    }
                }
                (Value::Text(t), _) => {
                    let y = raw.as_str();
                    match op {
                        Op::Lt => t.as_str() < y,
                        Op::Le => t.as_str() <= y,
                        Op::Gt => t.as_str() > y,
                        Op::Ge => t.as_str() >= y,
                        Op::Eq => t == y,
                        Op::Ne => t != y,
                        Op::Contains => unreachable!("handled above"),
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row() -> Vec<(String, Value)> {
        vec![
            ("snatch_deceleration_g".into(), Value::Num(27.5)),
            ("snatch_load_n".into(), Value::Num(120_000.0)),
            (
                "input".into(),
                Value::Text("configs/76ft-ribbon.toml".into()),
            ),
            ("full_open_t_s".into(), Value::Missing),
            ("status".into(), Value::Text("complete".into())),
        ]
    }

    fn run(text: &str) -> Result<bool, FilterError> {
        let r = row();
        let known: Vec<String> = r.iter().map(|c| c.0.clone()).collect();
        let e = check(&parse(text)?, &r, &known)?;
        Ok(eval(&e, &r))
    }

    #[test]
    fn expressions_evaluate_with_units_precedence_and_missing_values() {
        assert!(run("snatch_deceleration_g > 25 and input ~ 76ft").unwrap());
        assert!(!run("snatch_deceleration_g > 25 and input ~ 23ft").unwrap());
        assert!(run("snatch_load_n >= 120 kN").unwrap());
        assert!(run("snatch_load_n < 27000 lbf").unwrap());
        assert!(!run("snatch_load_n > 27000 lbf").unwrap());
        // and binds tighter than or; not and brackets.
        assert!(run("status == failed or snatch_deceleration_g > 25 and input ~ 76").unwrap());
        assert!(!run("(status == failed or snatch_deceleration_g > 25) and input ~ 23").unwrap());
        assert!(run("not status = failed").unwrap());
        assert!(run("status == 'complete'").unwrap());
        // A missing value fails every comparison on it (and its negation passes).
        assert!(!run("full_open_t_s > 0").unwrap() && !run("full_open_t_s <= 0").unwrap());
        assert!(run("not full_open_t_s > 0").unwrap());
    }

    #[test]
    fn bad_expressions_say_where() {
        let at = |t: &str| run(t).unwrap_err();
        let e = at("snatch_deceleration_g >");
        assert_eq!(e.position, 24, "{e}");
        let e = at("snatch_deceleration_g > 25 andd input ~ x");
        assert_eq!(e.position, 28, "{e}");
        let e = at("snatch_dec > 25");
        assert_eq!(e.position, 1);
        assert!(e.message.contains("no column 'snatch_dec'"), "{e}");
        let e = at("snatch_load_n > 25 s");
        assert_eq!(e.position, 17);
        assert!(e.message.contains("dimension"), "{e}");
        let e = at("snatch_load_n > big");
        assert!(e.message.contains("not one"), "{e}");
        let e = at("(status == failed");
        assert!(e.message.contains("')'"), "{e}");
        let e = at("status ? 3");
        assert_eq!(e.position, 8);
        let e = at("input ~ \"76");
        assert!(e.message.contains("quote"), "{e}");
    }
}
