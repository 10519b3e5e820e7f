//! Event files as labs write them, for `bfp kinetics`: a table (CSV, or the
//! JSON array of `bfp analyze --events --json`) whose columns are found by
//! name, case-insensitively, with units from the header or `--unit`, and
//! only the columns the analyses it can feed need. bfp's own files (the
//! columns of `bfp analyze --events`) are read as they always were: SI, one
//! event per row.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};
use serde_json::Value;

use crate::kinetics::Event;

/// A physical dimension a column is read in, and so the units it takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dim {
    Force,
    Rate,
    Time,
    Length,
}

impl Dim {
    fn name(self) -> &'static str {
        match self {
            Dim::Force => "force",
            Dim::Rate => "rate",
            Dim::Time => "time",
            Dim::Length => "length",
        }
    }

    /// The units understood (matched in any case) and their factor to SI.
    fn units(self) -> &'static [(&'static str, f64)] {
        match self {
            Dim::Force => &[("N", 1.0), ("nN", 1e-9), ("pN", 1e-12)],
            Dim::Rate => &[("N/s", 1.0), ("nN/s", 1e-9), ("pN/s", 1e-12)],
            Dim::Time => &[("s", 1.0), ("ms", 1e-3), ("us", 1e-6), ("µs", 1e-6)],
            Dim::Length => &[("m", 1.0), ("um", 1e-6), ("µm", 1e-6), ("nm", 1e-9)],
        }
    }
}

const DIMS: [Dim; 4] = [Dim::Force, Dim::Rate, Dim::Time, Dim::Length];

/// A unit's dimension and factor to SI, if it is one bfp knows.
fn unit(text: &str) -> Option<(Dim, f64)> {
    let t = text.trim().to_lowercase();
    DIMS.iter().find_map(|&d| {
        d.units()
            .iter()
            .find(|(u, _)| u.to_lowercase() == t)
            .map(|&(_, f)| (d, f))
    })
}

/// The columns bfp reads, and the dimension of each (None: no unit).
pub const FIELDS: [(&str, Option<Dim>); 10] = [
    ("bond", None),
    ("rupture_force", Some(Dim::Force)),
    ("loading_rate", Some(Dim::Rate)),
    ("clamp_force", Some(Dim::Force)),
    ("lifetime", Some(Dim::Time)),
    ("contact_duration", Some(Dim::Time)),
    ("contact_radius", Some(Dim::Length)),
    ("cycle", None),
    ("min_lifetime", Some(Dim::Time)),
    ("recording", None),
];

/// Columns that, together, only a file of `bfp analyze --events` has: the
/// detector's own bookkeeping, which no lab writes. Such a file was found
/// with a clamp window, which it does not state.
pub const BFP_SIGNATURE: [&str; 7] = [
    "stamp",
    "cycle",
    "contact_start",
    "contact_end",
    "rupture_stamp",
    "samples",
    "invalid_samples",
];

/// How a user says to read files: header names and units.
#[derive(Clone, Debug, Default)]
pub struct Format {
    /// (bfp's column name, the file's header), from `--column NAME=HEADER`.
    pub columns: Vec<(String, String)>,
    /// The unit of each dimension for columns whose header states none
    /// (factor to SI), from `--unit DIM=UNIT`.
    pub units: Vec<(Dim, f64)>,
    /// Every event's contact area (m^2), from `--contact-area`.
    pub contact_area: Option<f64>,
}

impl Format {
    /// From the `--column` and `--unit` arguments as given.
    pub fn parse(
        columns: &[String],
        units: &[String],
        contact_area_um2: Option<f64>,
    ) -> Result<Format> {
        let mut f = Format::default();
        for c in columns {
            let (name, header) = c
                .split_once('=')
                .ok_or_else(|| anyhow!("--column {c:?}: give NAME=HEADER, e.g. lifetime=t"))?;
            let name = name.trim().to_lowercase();
            if !FIELDS.iter().any(|(n, _)| *n == name) {
                let names: Vec<&str> = FIELDS.iter().map(|(n, _)| *n).collect();
                bail!("--column {c:?}: {name} is not one of {}", names.join(", "));
            }
            f.columns.push((name, header.trim().to_string()));
        }
        for u in units {
            let (dim, text) = u
                .split_once('=')
                .ok_or_else(|| anyhow!("--unit {u:?}: give DIM=UNIT, e.g. force=pN"))?;
            let dim = DIMS
                .into_iter()
                .find(|d| d.name() == dim.trim().to_lowercase())
                .ok_or_else(|| anyhow!("--unit {u:?}: {dim} is not force, rate, time or length"))?;
            match unit(text) {
                Some((d, factor)) if d == dim => f.units.push((dim, factor)),
                _ => bail!(
                    "--unit {u:?}: {text} is not a {} unit ({})",
                    dim.name(),
                    dim.units()
                        .iter()
                        .map(|(u, _)| *u)
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            }
        }
        if let Some(a) = contact_area_um2 {
            if !(a > 0.0 && a.is_finite()) {
                bail!("--contact-area {a} is not a positive number (um^2)");
            }
            f.contact_area = Some(a * 1e-12);
        }
        Ok(f)
    }

    fn default_factor(&self, dim: Dim) -> f64 {
        self.units
            .iter()
            .rev()
            .find(|(d, _)| *d == dim)
            .map_or(1.0, |&(_, f)| f)
    }
}

/// A header split into its name (lowercase, spaces and hyphens as
/// underscores) and the unit it states: `NAME [UNIT]`, `NAME (UNIT)` or
/// `NAME_UNIT` (the last only for a unit bfp knows).
pub fn split_header(header: &str) -> (String, Option<String>) {
    let h = header.trim();
    let norm = |s: &str| {
        s.trim()
            .to_lowercase()
            .replace([' ', '-'], "_")
            .trim_matches('_')
            .to_string()
    };
    for (open, close) in [('[', ']'), ('(', ')')] {
        if let (Some(a), true) = (h.rfind(open), h.ends_with(close)) {
            let name = norm(&h[..a]);
            if !name.is_empty() {
                return (name, Some(h[a + 1..h.len() - 1].trim().to_string()));
            }
        }
    }
    let name = norm(h);
    if let Some((stem, suffix)) = name.rsplit_once('_') {
        if !stem.is_empty() && unit(suffix).is_some() {
            return (stem.to_string(), Some(suffix.to_string()));
        }
    }
    (name, None)
}

/// A file's rows as text, by header.
pub struct Table {
    pub headers: Vec<String>,
    pub rows: Vec<Vec<String>>,
    /// Numbers may be written with a decimal comma (a `;` or tab separated
    /// file, as spreadsheets in many locales write).
    pub decimal_comma: bool,
}

/// The file is not an event file at all (skipped when found in a folder).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct NotEventFile(pub String);

fn not_events(msg: String) -> anyhow::Error {
    anyhow::Error::new(NotEventFile(msg))
}

/// The separator of a header line: the most frequent of `,` `;` tab (a
/// comma on a tie or none).
fn sniff(header_line: &str) -> u8 {
    let count = |c: char| header_line.matches(c).count();
    let (comma, semi, tab) = (count(','), count(';'), count('\t'));
    if semi > comma && semi >= tab {
        b';'
    } else if tab > comma && tab > semi {
        b'\t'
    } else {
        b','
    }
}

/// A CSV file: a byte-order mark and CRLF line ends are fine, the
/// separator sniffed from the header line, quoting by RFC 4180.
pub fn csv_table(path: &Path, text: &str) -> Result<Table> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let first = text
        .lines()
        .find(|l| !l.trim().is_empty())
        .ok_or_else(|| not_events(format!("{}: empty CSV", path.display())))?;
    let sep = sniff(first);
    let mut r = csv::ReaderBuilder::new()
        .delimiter(sep)
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let headers: Vec<String> = r
        .headers()
        .with_context(|| format!("{}: the header row", path.display()))?
        .iter()
        .map(str::to_string)
        .collect();
    let mut rows = Vec::new();
    for (i, rec) in r.records().enumerate() {
        let rec = rec.map_err(|e| match e.kind() {
            csv::ErrorKind::UnequalLengths {
                expected_len, len, ..
            } => anyhow!(
                "{}: row {} has {len} fields, the header {expected_len}",
                path.display(),
                i + 1
            ),
            _ => anyhow!("{}: row {}: {e}", path.display(), i + 1),
        })?;
        if rec.iter().all(str::is_empty) {
            continue;
        }
        rows.push(rec.iter().map(str::to_string).collect());
    }
    Ok(Table {
        headers,
        rows,
        decimal_comma: sep != b',',
    })
}

/// The JSON array of `bfp analyze --events --json` (objects; NaN as null)
/// as a table: the keys of all rows in the order first seen.
pub fn json_table(path: &Path, text: &str) -> Result<Table> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let v: Value = serde_json::from_str(text)
        .map_err(|e| not_events(format!("{}: not JSON ({e})", path.display())))?;
    let rows = v.as_array().ok_or_else(|| {
        not_events(format!(
            "{}: expected a JSON array of events",
            path.display()
        ))
    })?;
    let mut headers: Vec<String> = Vec::new();
    for r in rows {
        let o = r.as_object().ok_or_else(|| {
            not_events(format!(
                "{}: expected a JSON array of objects",
                path.display()
            ))
        })?;
        for k in o.keys() {
            if !headers.contains(k) {
                headers.push(k.clone());
            }
        }
    }
    let text_of = |v: Option<&Value>| match v {
        None | Some(Value::Null) => String::new(),
        Some(Value::String(s)) => s.clone(),
        // Rust's shortest round-trip formatting: the number reads back exactly.
        Some(Value::Number(n)) => n
            .as_f64()
            .map_or_else(|| n.to_string(), |x| format!("{x:e}")),
        Some(other) => other.to_string(),
    };
    Ok(Table {
        rows: rows
            .iter()
            .map(|r| headers.iter().map(|h| text_of(r.get(h))).collect())
            .collect(),
        headers,
        decimal_comma: false,
    })
}

/// Which window an input's lifetimes are fitted with, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct Window {
    /// s
    pub min_lifetime: f64,
    pub reason: String,
}

/// An event file's events, each one's cycle and recording name (if the
/// file gives them), and the window they get.
pub struct FileEvents {
    pub events: Vec<Event>,
    pub cycles: Vec<u64>,
    pub names: Vec<Option<String>>,
    pub window: Window,
}

/// A column found: its index and its factor to SI.
#[derive(Clone, Copy)]
struct Col {
    index: usize,
    factor: f64,
}

/// A boolean as spreadsheets and scripts write it.
pub fn boolean(s: &str) -> Option<bool> {
    match s.trim().to_lowercase().as_str() {
        "true" | "yes" | "1" => Some(true),
        "false" | "no" | "0" => Some(false),
        _ => None,
    }
}

/// The analyses and the columns each needs (bond and contact_radius for
/// adhesion; the radius may come from `--contact-area`).
const NEEDS: [(&str, &[&str]); 3] = [
    ("lifetimes need", &["clamp_force", "lifetime"]),
    ("a spectrum needs", &["rupture_force", "loading_rate"]),
    (
        "adhesion needs",
        &["contact_duration", "bond", "contact_radius"],
    ),
];

/// The events of a table. `flag`: `--min-lifetime`, which overrides the
/// window of every event file.
pub fn events(path: &Path, table: &Table, fmt: &Format, flag: Option<f64>) -> Result<FileEvents> {
    let split: Vec<(String, Option<String>)> =
        table.headers.iter().map(|h| split_header(h)).collect();
    // bfp's own files are SI whatever --unit says: --unit is for the lab
    // files read beside them.
    let own = BFP_SIGNATURE
        .iter()
        .all(|s| split.iter().any(|(n, _)| n == s));
    let mut cols: Vec<Option<Col>> = Vec::new();
    for (name, dim) in FIELDS {
        // A --column whose header this file lacks leaves the column found
        // by bfp's own name: one command can pool a lab's files with bfp's.
        let mapped = fmt
            .columns
            .iter()
            .rev()
            .filter(|(n, _)| n == name)
            .find_map(|(_, header)| {
                // The exact header first: "r" and "R" may be two columns.
                let want = header.to_lowercase();
                let (want_name, _) = split_header(header);
                let trimmed = |h: &String| h.trim().to_string();
                table
                    .headers
                    .iter()
                    .position(|h| trimmed(h) == header.as_str())
                    .or_else(|| {
                        table
                            .headers
                            .iter()
                            .position(|h| h.trim().to_lowercase() == want)
                    })
                    .or_else(|| split.iter().position(|(n, _)| *n == want_name))
            });
        let index = mapped.or_else(|| split.iter().position(|(n, _)| n == name));
        let Some(index) = index else {
            cols.push(None);
            continue;
        };
        let factor = match (dim, &split[index].1) {
            (None, _) => 1.0,
            (Some(d), Some(u)) => match unit(u) {
                Some((ud, f)) if ud == d => f,
                _ => bail!(
                    "{}: column {:?} ({name}) is in {u}, not a {} unit ({})",
                    path.display(),
                    table.headers[index],
                    d.name(),
                    d.units()
                        .iter()
                        .map(|(u, _)| *u)
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            },
            (Some(_), None) if own => 1.0,
            (Some(d), None) => fmt.default_factor(d),
        };
        cols.push(Some(Col { index, factor }));
    }
    let col = |name: &str| {
        let k = FIELDS
            .iter()
            .position(|(n, _)| *n == name)
            .expect("a known field");
        cols[k]
    };
    let has = |name: &str| {
        col(name).is_some() || (name == "contact_radius" && fmt.contact_area.is_some())
    };
    // An empty JSON array has no keys to check: it is an input with no
    // events (an error only if no input has any).
    let empty = table.headers.is_empty() && table.rows.is_empty();
    if !empty && !NEEDS.iter().any(|(_, need)| need.iter().all(|c| has(c))) {
        let missing: Vec<Vec<&str>> = NEEDS
            .iter()
            .map(|(_, need)| need.iter().copied().filter(|c| !has(c)).collect())
            .collect();
        let text: Vec<String> = NEEDS
            .iter()
            .zip(&missing)
            .map(|((what, _), m)| {
                let area = if m.contains(&"contact_radius") {
                    " (or --contact-area)"
                } else {
                    ""
                };
                format!("{what} {}{area}", m.join(", "))
            })
            .collect();
        // The example maps the nearest analysis's missing names onto the
        // headers bfp did not recognise, in order: for a lab's "F,t" file,
        // exactly what to type.
        let nearest = missing
            .iter()
            .min_by_key(|m| m.len())
            .expect("three analyses");
        let used: Vec<usize> = cols.iter().flatten().map(|c| c.index).collect();
        let mut spare = (0..table.headers.len()).filter(|i| !used.contains(i));
        let example: Vec<String> = nearest
            .iter()
            .map(|name| {
                let header = spare
                    .next()
                    .map_or("HEADER".to_string(), |i| table.headers[i].clone());
                format!("--column {name}={header}")
            })
            .collect();
        return Err(not_events(format!(
            "{}: no analysis has the columns it needs: {} (the headers: {}); map the file's headers onto these names with --column NAME=HEADER, e.g. {}",
            path.display(),
            text.join("; "),
            table.headers.join(", "),
            example.join(" ")
        )));
    }
    let window = match flag {
        Some(m) => Window {
            min_lifetime: m,
            reason: "--min-lifetime".into(),
        },
        None if col("min_lifetime").is_some() => Window {
            min_lifetime: 0.0,
            reason: "the file's min_lifetime column (0 where empty)".into(),
        },
        None if own => Window {
            min_lifetime: crate::kinetics::DEFAULT_MIN_LIFETIME,
            reason: "a bfp analyze --events file, which does not state its window: the detector's default event_clamp_min_duration".into(),
        },
        None => Window {
            min_lifetime: 0.0,
            reason: "not a bfp analyze --events file and no --min-lifetime: no window".into(),
        },
    };
    let (mut out, mut cycles, mut names) = (Vec::new(), Vec::new(), Vec::new());
    for (i, f) in table.rows.iter().enumerate() {
        let row = i + 1;
        let field = |name: &str| col(name).map(|c| (c, f[c.index].as_str()));
        let number = |name: &str| -> Result<f64> {
            let Some((c, s)) = field(name) else {
                return Ok(f64::NAN);
            };
            if s.is_empty() {
                return Ok(f64::NAN);
            }
            let parsed = s.parse::<f64>().or_else(|e| {
                if table.decimal_comma && s.contains(',') && !s.contains('.') {
                    s.replace(',', ".").parse::<f64>()
                } else {
                    Err(e)
                }
            });
            parsed.map(|x| x * c.factor).map_err(|_| {
                anyhow!(
                    "{}: row {row}: `{}` {s:?} is not a number",
                    path.display(),
                    table.headers[c.index]
                )
            })
        };
        let rupture_force = number("rupture_force")?;
        let lifetime = number("lifetime")?;
        let implied = lifetime.is_finite() || rupture_force.is_finite();
        let bond = match field("bond") {
            Some((_, "")) | None => implied,
            Some((c, s)) => boolean(s).ok_or_else(|| {
                anyhow!(
                    "{}: row {row}: `{}` {s:?} is not true/false, yes/no or 1/0",
                    path.display(),
                    table.headers[c.index]
                )
            })?,
        };
        let contact_radius = match fmt.contact_area {
            Some(a) => (a / std::f64::consts::PI).sqrt(),
            None => number("contact_radius")?,
        };
        let own_window = number("min_lifetime")?;
        let min_lifetime = match flag {
            Some(m) => m,
            None if own_window.is_finite() => own_window,
            None => window.min_lifetime,
        };
        out.push(Event {
            bond,
            rupture_force,
            loading_rate: number("loading_rate")?,
            clamp_force: number("clamp_force")?,
            lifetime,
            contact_duration: number("contact_duration")?,
            contact_radius,
            min_lifetime,
        });
        let cycle = number("cycle")?;
        cycles.push(if cycle.is_finite() {
            cycle as u64
        } else {
            row as u64
        });
        names.push(
            field("recording")
                .map(|(_, s)| s.to_string())
                .filter(|s| !s.is_empty()),
        );
    }
    Ok(FileEvents {
        events: out,
        cycles,
        names,
        window,
    })
}

/// Files and folders -> (file, found in a folder), folders expanded
/// (sorted) to their .mcap/.json/.csv files.
pub fn expand(inputs: &[PathBuf]) -> Result<Vec<(PathBuf, bool)>> {
    const EXTS: [&str; 3] = ["mcap", "json", "csv"];
    let mut out = Vec::new();
    for p in inputs {
        if p.is_dir() {
            let mut files: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| format!("{}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| {
                    f.is_file()
                        && f.extension()
                            .and_then(|e| e.to_str())
                            .is_some_and(|e| EXTS.contains(&e.to_ascii_lowercase().as_str()))
                })
                .collect();
            files.sort();
            if files.is_empty() {
                bail!("{}: no .mcap, .json, .csv files in the folder", p.display());
            }
            out.extend(files.into_iter().map(|f| (f, true)));
        } else if p.is_file() {
            out.push((p.clone(), false));
        } else {
            bail!("{}: no such file or folder", p.display());
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn headers_give_their_name_and_unit() {
        let s = |h: &str| split_header(h);
        assert_eq!(s("F [pN]"), ("f".into(), Some("pN".into())));
        assert_eq!(s("Lifetime (ms)"), ("lifetime".into(), Some("ms".into())));
        assert_eq!(s("lifetime_ms"), ("lifetime".into(), Some("ms".into())));
        assert_eq!(s("Clamp Force"), ("clamp_force".into(), None));
        assert_eq!(s("contact_radius"), ("contact_radius".into(), None));
        assert_eq!(
            s("loading_rate_pN/s"),
            ("loading_rate".into(), Some("pn/s".into()))
        );
        assert_eq!(unit("µm"), Some((Dim::Length, 1e-6)));
        assert_eq!(unit("furlong"), None);
    }

    #[test]
    fn the_separator_is_the_header_lines_most_frequent() {
        assert_eq!(sniff("a,b,c"), b',');
        assert_eq!(sniff("a;b;c"), b';');
        assert_eq!(sniff("a\tb\tc"), b'\t');
        assert_eq!(sniff("f"), b',');
    }
}
