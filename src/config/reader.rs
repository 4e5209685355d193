//! A typed reader over a TOML table that records every key it was asked for, so that anything left
//! over is an unknown key reported with the nearest valid one.

use std::collections::BTreeSet;
use std::fmt;

use toml::Value;

/// A scene file that cannot be used: names the file, the key, the value and what is allowed.
#[derive(Debug, Clone, thiserror::Error)]
#[error("{file}: {message}")]
pub struct ConfigError {
    pub file: String,
    pub key: String,
    pub message: String,
}

impl ConfigError {
    pub fn new(file: &str, key: &str, message: impl Into<String>) -> Self {
        ConfigError {
            file: file.to_string(),
            key: key.to_string(),
            message: message.into(),
        }
    }
}

/// Allowed interval of a number, with its unit for messages.
#[derive(Clone, Copy, Debug)]
pub struct Range {
    pub min: f64,
    pub min_inclusive: bool,
    pub max: f64,
    pub max_inclusive: bool,
    pub unit: &'static str,
}

impl Range {
    /// min ≤ x ≤ max.
    pub const fn closed(min: f64, max: f64, unit: &'static str) -> Self {
        Range {
            min,
            min_inclusive: true,
            max,
            max_inclusive: true,
            unit,
        }
    }
    /// min < x ≤ max.
    pub const fn left_open(min: f64, max: f64, unit: &'static str) -> Self {
        Range {
            min,
            min_inclusive: false,
            max,
            max_inclusive: true,
            unit,
        }
    }
    fn contains(&self, x: f64) -> bool {
        let lo = if self.min_inclusive {
            x >= self.min
        } else {
            x > self.min
        };
        let hi = if self.max_inclusive {
            x <= self.max
        } else {
            x < self.max
        };
        lo && hi && !x.is_nan()
    }
}

impl fmt::Display for Range {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let l = if self.min_inclusive { "[" } else { "(" };
        let r = if self.max_inclusive { "]" } else { ")" };
        write!(f, "{l}{}, {}{r}", self.min, self.max)?;
        if !self.unit.is_empty() {
            write!(f, " {}", self.unit)?;
        }
        Ok(())
    }
}

/// Reads typed values out of a scene table by dotted key.
pub struct Reader<'a> {
    pub file: &'a str,
    root: &'a toml::Table,
    asked: BTreeSet<String>,
}

fn type_name(v: &Value) -> &'static str {
    match v {
        Value::String(_) => "a string",
        Value::Integer(_) => "an integer",
        Value::Float(_) => "a float",
        Value::Boolean(_) => "a boolean",
        Value::Datetime(_) => "a datetime",
        Value::Array(_) => "an array",
        Value::Table(_) => "a table",
    }
}

/// A TOML number as f64: a float, or an integer where a float is asked for.
fn number(v: &Value) -> Option<f64> {
    match v {
        Value::Float(f) => Some(*f),
        Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

impl<'a> Reader<'a> {
    pub fn new(file: &'a str, root: &'a toml::Table) -> Self {
        Reader {
            file,
            root,
            asked: BTreeSet::new(),
        }
    }

    fn get(&mut self, key: &str) -> Option<&'a Value> {
        self.asked.insert(key.to_string());
        let mut parts = key.split('.');
        let mut cur = self.root.get(parts.next()?)?;
        for p in parts {
            cur = cur.as_table()?.get(p)?;
        }
        Some(cur)
    }

    fn err(&self, key: &str, msg: impl Into<String>) -> ConfigError {
        ConfigError::new(self.file, key, msg)
    }

    /// A number in `range`; integers are accepted where a float is asked for.
    pub fn f64(&mut self, key: &str, default: f64, range: Range) -> Result<f64, ConfigError> {
        Ok(self.opt_f64(key, range)?.unwrap_or(default))
    }

    /// An optional number in `range`.
    pub fn opt_f64(&mut self, key: &str, range: Range) -> Result<Option<f64>, ConfigError> {
        let Some(v) = self.get(key) else {
            return Ok(None);
        };
        let Some(x) = number(v) else {
            return Err(self.err(
                key,
                format!(
                    "`{key}` must be a number in {range}, got {} {v}",
                    type_name(v)
                ),
            ));
        };
        if !range.contains(x) {
            return Err(self.err(
                key,
                format!("`{key}` = {x} is out of range; allowed {range}"),
            ));
        }
        Ok(Some(x))
    }

    /// An optional array of number pairs `[[a, b], ...]` (at least one), each `a` in `first` and
    /// `b` in `second`; `names` name the two for messages.
    pub fn opt_pairs(
        &mut self,
        key: &str,
        names: (&str, &str),
        first: Range,
        second: Range,
    ) -> Result<Option<Vec<(f64, f64)>>, ConfigError> {
        let Some(v) = self.get(key) else {
            return Ok(None);
        };
        let shape = |got: String| {
            self.err(
                key,
                format!(
                    "`{key}` must be an array of [{}, {}] pairs of numbers, e.g. [[0.0, 1.0], [2.0, 0.0]], got {got}",
                    names.0, names.1
                ),
            )
        };
        let Value::Array(list) = v else {
            return Err(shape(format!("{} {v}", type_name(v))));
        };
        if list.is_empty() {
            return Err(shape("an empty array".into()));
        }
        let mut out = Vec::with_capacity(list.len());
        for item in list {
            let pair = match item {
                Value::Array(p) if p.len() == 2 => (number(&p[0]), number(&p[1])),
                other => return Err(shape(format!("{} {other} in it", type_name(other)))),
            };
            let (Some(a), Some(b)) = pair else {
                return Err(shape(format!("{item} in it")));
            };
            for (x, name, range) in [(a, names.0, first), (b, names.1, second)] {
                if !range.contains(x) {
                    return Err(self.err(
                        key,
                        format!(
                            "`{key}` holds {name} {x} in {item}, out of range; allowed {range}"
                        ),
                    ));
                }
            }
            out.push((a, b));
        }
        Ok(Some(out))
    }

    /// An integer in [min, max].
    pub fn u64(&mut self, key: &str, default: u64, min: u64, max: u64) -> Result<u64, ConfigError> {
        let Some(v) = self.get(key) else {
            return Ok(default);
        };
        match v {
            Value::Integer(i) if *i >= min as i64 && (*i as u64) <= max => Ok(*i as u64),
            Value::Integer(i) => Err(self.err(
                key,
                format!("`{key}` = {i} is out of range; allowed [{min}, {max}]"),
            )),
            other => Err(self.err(
                key,
                format!(
                    "`{key}` must be an integer in [{min}, {max}], got {} {other}",
                    type_name(other)
                ),
            )),
        }
    }

    pub fn bool(&mut self, key: &str, default: bool) -> Result<bool, ConfigError> {
        match self.get(key) {
            None => Ok(default),
            Some(Value::Boolean(b)) => Ok(*b),
            Some(other) => Err(self.err(
                key,
                format!(
                    "`{key}` must be true or false, got {} {other}",
                    type_name(other)
                ),
            )),
        }
    }

    pub fn string(&mut self, key: &str, default: &str) -> Result<String, ConfigError> {
        Ok(self.opt_string(key)?.unwrap_or_else(|| default.to_string()))
    }

    pub fn opt_string(&mut self, key: &str) -> Result<Option<String>, ConfigError> {
        match self.get(key) {
            None => Ok(None),
            Some(Value::String(s)) => Ok(Some(s.clone())),
            Some(other) => Err(self.err(
                key,
                format!("`{key}` must be a string, got {} {other}", type_name(other)),
            )),
        }
    }

    /// An array of strings, each one of `allowed`, without repeats.
    pub fn string_list(
        &mut self,
        key: &str,
        default: &[&str],
        allowed: &[&str],
    ) -> Result<Vec<String>, ConfigError> {
        let list: Vec<String> = match self.get(key) {
            None => return Ok(default.iter().map(|s| s.to_string()).collect()),
            Some(Value::Array(a)) => a
                .iter()
                .map(|v| match v {
                    Value::String(s) => Ok(s.clone()),
                    other => Err(self.err(
                        key,
                        format!(
                            "`{key}` must be an array of strings, got {} {other} in it",
                            type_name(other)
                        ),
                    )),
                })
                .collect::<Result<_, _>>()?,
            Some(other) => {
                return Err(self.err(
                    key,
                    format!(
                        "`{key}` must be an array of strings, e.g. [\"{}\"], got {} {other}",
                        allowed.first().copied().unwrap_or(""),
                        type_name(other)
                    ),
                ))
            }
        };
        for (k, s) in list.iter().enumerate() {
            if !allowed.contains(&s.as_str()) {
                let hint = nearest(s, allowed)
                    .map(|n| format!(" (did you mean \"{n}\"?)"))
                    .unwrap_or_default();
                return Err(self.err(
                    key,
                    format!(
                        "`{key}` holds \"{s}\", which is not allowed{hint}; choose from {}",
                        allowed.join(", ")
                    ),
                ));
            }
            if list[..k].contains(s) {
                return Err(self.err(key, format!("`{key}` lists \"{s}\" twice")));
            }
        }
        Ok(list)
    }

    /// One of `allowed` (a string).
    pub fn choice(
        &mut self,
        key: &str,
        default: &str,
        allowed: &[&str],
    ) -> Result<String, ConfigError> {
        let s = self.string(key, default)?;
        if allowed.contains(&s.as_str()) {
            Ok(s)
        } else {
            Err(self.err(
                key,
                format!(
                    "`{key}` = \"{s}\" is not allowed; choose one of {}",
                    allowed.join(", ")
                ),
            ))
        }
    }

    /// Errors on the first key present in the table that nobody asked for.
    pub fn finish(self) -> Result<(), ConfigError> {
        let mut present = vec![];
        collect_keys(self.root, "", &mut present);
        let sections: BTreeSet<String> = self
            .asked
            .iter()
            .filter_map(|k| k.split_once('.').map(|(s, _)| s.to_string()))
            .collect();
        for key in present {
            if self.asked.contains(&key) {
                continue;
            }
            let section = key.split('.').next().unwrap_or_default();
            let candidates: Vec<&str> = if sections.contains(section) || !key.contains('.') {
                self.asked.iter().map(String::as_str).collect()
            } else {
                sections.iter().map(String::as_str).collect()
            };
            let probe = if sections.contains(section) {
                key.as_str()
            } else {
                section
            };
            let hint = nearest(probe, &candidates)
                .map(|n| format!("; did you mean `{n}`?"))
                .unwrap_or_default();
            let what = if sections.contains(section) || !key.contains('.') {
                format!("unknown key `{key}`{hint}")
            } else {
                format!("unknown section `[{section}]` (key `{key}`){hint}")
            };
            return Err(ConfigError::new(self.file, &key, what));
        }
        Ok(())
    }
}

fn collect_keys(t: &toml::Table, prefix: &str, out: &mut Vec<String>) {
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            Value::Table(sub) => collect_keys(sub, &key, out),
            _ => out.push(key),
        }
    }
}

/// Levenshtein distance.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != *cb))
                .min(prev[j + 1] + 1)
                .min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// The candidate nearest to `key`, if reasonably close.
pub fn nearest<'c>(key: &str, candidates: &[&'c str]) -> Option<&'c str> {
    candidates
        .iter()
        .map(|c| (edit_distance(key, c), *c))
        .min()
        .filter(|(d, c)| *d <= (c.len() / 2).max(3))
        .map(|(_, c)| c)
}

/// Sets a dotted key in a table (from `--set KEY=VALUE`), creating sections as needed. VALUE is read
/// as a TOML value, or as a string when it is not one.
pub fn set_dotted(root: &mut toml::Table, file: &str, assignment: &str) -> Result<(), ConfigError> {
    let Some((key, raw)) = assignment.split_once('=') else {
        return Err(ConfigError::new(
            file,
            assignment,
            format!("--set `{assignment}` must have the form KEY=VALUE (e.g. cavity.reynolds=400)"),
        ));
    };
    let key = key.trim();
    let raw = raw.trim();
    if key.is_empty() || key.split('.').any(str::is_empty) {
        return Err(ConfigError::new(
            file,
            key,
            format!("--set `{assignment}`: empty key"),
        ));
    }
    let value = match toml::from_str::<toml::Table>(&format!("v = {raw}")) {
        Ok(mut t) => t.remove("v").unwrap_or(Value::String(raw.to_string())),
        Err(_) => Value::String(raw.to_string()),
    };
    let parts: Vec<&str> = key.split('.').collect();
    let mut cur = root;
    for p in &parts[..parts.len() - 1] {
        let entry = cur
            .entry(p.to_string())
            .or_insert_with(|| Value::Table(Default::default()));
        cur = match entry {
            Value::Table(t) => t,
            _ => {
                return Err(ConfigError::new(
                    file,
                    key,
                    format!("--set `{key}`: `{p}` is a value, not a section"),
                ))
            }
        };
    }
    cur.insert(parts[parts.len() - 1].to_string(), value);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_key() {
        assert_eq!(
            nearest("cavity.reynols", &["cavity.reynolds", "cavity.resolution"]),
            Some("cavity.reynolds")
        );
        assert_eq!(nearest("zzzzzzzzzz", &["run.end_time"]), None);
    }

    /// Regression (issue 15): a unitless key's type error printed an empty unit, "must be a
    /// number (), got ..."; it names the allowed range, with the unit where there is one.
    #[test]
    fn type_error_names_the_range_and_no_empty_unit() {
        let t: toml::Table = toml::from_str("a = \"x\"\nb = true\n").unwrap();
        let mut r = Reader::new("f.toml", &t);
        let e = r
            .f64("a", 1.0, Range::left_open(0.0, 10.0, ""))
            .unwrap_err()
            .message;
        assert_eq!(e, "`a` must be a number in (0, 10], got a string \"x\"");
        let e = r
            .f64("b", 1.0, Range::closed(0.0, 5.0, "s"))
            .unwrap_err()
            .message;
        assert_eq!(e, "`b` must be a number in [0, 5] s, got a boolean true");
    }

    #[test]
    fn set_parses_values() {
        let mut t = toml::Table::new();
        set_dotted(&mut t, "f", "a.b=3").unwrap();
        set_dotted(&mut t, "f", "a.c=f32").unwrap();
        set_dotted(&mut t, "f", "a.d=0.5").unwrap();
        assert_eq!(t["a"]["b"].as_integer(), Some(3));
        assert_eq!(t["a"]["c"].as_str(), Some("f32"));
        assert_eq!(t["a"]["d"].as_float(), Some(0.5));
        assert!(set_dotted(&mut t, "f", "nokey").is_err());
    }
}
