//! The projector's response: the light it gives for each gray level, relative to
//! gray 255, and its inverse.
//!
//! Either the power law of `projector gamma G, floor F` or a measured table
//! (`projector response "lut.csv"`, [`parse_csv`]). A table is read as a
//! piecewise-linear curve between its 256 levels: the 16-bit image and the
//! continuous inverse both use that curve, and on it rounding the continuous gray
//! level picks, of the two levels around a light, the one whose light is nearer.

use std::ops::Range;
use std::sync::Arc;

/// Relative light `L(g)` of gray level `g`, with `L(255) = 1`.
#[derive(Clone, Debug, PartialEq)]
pub enum Response {
    /// `L = floor + (1 - floor) (g / max)^gamma`.
    Power { gamma: f64, floor: f64 },
    /// Measured light of gray 0..=255, non-decreasing, normalised so that the last is 1.
    Table(Arc<[f64; 256]>),
}

impl Response {
    /// Relative light of the (possibly fractional) gray level `g` out of `max`
    /// (255 or 65535).
    #[inline]
    pub fn light(&self, g: f64, max: f64) -> f64 {
        match self {
            Response::Power { gamma, floor } => floor + (1.0 - floor) * pow(g / max, *gamma),
            Response::Table(t) => {
                let x = (g / max * 255.0).clamp(0.0, 255.0);
                let i = (x.floor() as usize).min(254);
                let f = x - i as f64;
                t[i] + f * (t[i + 1] - t[i])
            }
        }
    }

    /// The light of gray 0: the darkest the projector shows.
    pub fn floor(&self) -> f64 {
        self.light(0.0, 255.0)
    }

    /// The continuous gray level in `0..=max` whose light is `q` (clamped to what the
    /// projector shows); on a flat stretch of a table, the lowest such level.
    #[inline]
    pub fn level(&self, q: f64, max: f64) -> f64 {
        match self {
            Response::Power { gamma, floor } => {
                let lin = ((q - floor) / (1.0 - floor)).clamp(0.0, 1.0);
                max * pow(lin, 1.0 / gamma)
            }
            Response::Table(t) => {
                if q <= t[0] {
                    return 0.0;
                }
                if q >= t[255] {
                    return max;
                }
                // First level at least q: 1..=255 here, with t[k - 1] < q <= t[k].
                let k = t.partition_point(|&l| l < q);
                let x = (k - 1) as f64 + (q - t[k - 1]) / (t[k] - t[k - 1]);
                x / 255.0 * max
            }
        }
    }
}

/// What is wrong with a response table, and where (byte ranges in its text).
/// `x^e`, with the linear projector (`gamma 1`, the default) spared a `powf` per
/// pixel: `pow(x, 1)` is `x` exactly, so the result is the same bits.
#[inline]
fn pow(x: f64, e: f64) -> f64 {
    if e == 1.0 { x } else { x.powf(e) }
}

#[derive(Clone, Debug, PartialEq)]
pub struct CsvError {
    pub problem: CsvProblem,
    pub message: String,
    pub at: Range<usize>,
    pub label: &'static str,
    /// Another line that explains the first (the earlier row of a duplicate, the
    /// brighter row before a darker one).
    pub also: Option<(Range<usize>, &'static str)>,
    pub help: &'static str,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CsvProblem {
    /// The header, a row's shape, or a number that is not one.
    Format,
    /// A gray level out of 0..=255, given twice, or missing.
    Grays,
    /// A negative or non-finite light.
    Negative,
    /// Light falls as gray rises, or the table is constant.
    NotMonotone,
}

/// Read a response table: a header line `gray,light`, then one row `G,L` per gray
/// level 0..=255, each exactly once, in any order. Blank lines and lines starting
/// with `#` are skipped; spaces around fields are allowed. Light must be finite, not
/// negative and non-decreasing in gray (a measured curve may sit at its floor for the
/// darkest levels) with `L(255) > L(0)`; any scale, normalised here so that
/// `L(255) = 1`.
pub fn parse_csv(text: &str) -> Result<[f64; 256], CsvError> {
    let err = |problem, message: String, at: Range<usize>, label, help| CsvError {
        problem,
        message,
        at,
        label,
        also: None,
        help,
    };
    let mut lines = Vec::new();
    let mut at = 0;
    for raw in text.split_inclusive('\n') {
        let body = raw.trim_end_matches(['\n', '\r']);
        let lead = body.len() - body.trim_start().len();
        let line = body.trim();
        if !line.is_empty() && !line.starts_with('#') {
            lines.push((line, at + lead..at + lead + line.len()));
        }
        at += raw.len();
    }
    let Some(((header, hspan), rows)) = lines.split_first() else {
        return Err(err(
            CsvProblem::Format,
            "the response table is empty".into(),
            0..text.len(),
            "no header and no rows",
            "the first line is the header `gray,light`, then one row per gray level 0 … 255",
        ));
    };
    let names: Vec<String> = header.split(',').map(|s| s.trim().to_lowercase()).collect();
    if names != ["gray", "light"] {
        return Err(err(
            CsvProblem::Format,
            "the response table's header must be `gray,light`".into(),
            hspan.clone(),
            "expected the header `gray,light`",
            "the first line names the columns: `gray,light`",
        ));
    }
    let mut light = [f64::NAN; 256];
    let mut where_ = vec![None::<Range<usize>>; 256];
    for (line, span) in rows {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != 2 {
            return Err(err(
                CsvProblem::Format,
                format!(
                    "a row of the response table has {} field{}, not 2",
                    fields.len(),
                    if fields.len() == 1 { "" } else { "s" }
                ),
                span.clone(),
                "expected `gray,light`",
                "each row is a gray level and its measured light, e.g. `128,0.218`",
            ));
        }
        let g = match fields[0].parse::<u32>() {
            Ok(g) if g <= 255 => g as usize,
            Ok(_) => {
                return Err(err(
                    CsvProblem::Grays,
                    format!("gray level {} is out of 0 … 255", fields[0]),
                    span.clone(),
                    "not an 8-bit gray level",
                    "the table has one row for each gray level 0 … 255",
                ));
            }
            Err(_) => {
                return Err(err(
                    CsvProblem::Format,
                    format!("`{}` is not a gray level", fields[0]),
                    span.clone(),
                    "expected a whole number 0 … 255",
                    "each row is a gray level and its measured light, e.g. `128,0.218`",
                ));
            }
        };
        let l = match fields[1].parse::<f64>() {
            Ok(l) if l.is_finite() && l >= 0.0 => l,
            Ok(l) => {
                return Err(err(
                    CsvProblem::Negative,
                    format!("the light of gray {g} is {l}: it must be finite and not negative"),
                    span.clone(),
                    "negative or not finite",
                    "light is measured power (any unit); subtract the camera's dark frame, not more",
                ));
            }
            Err(_) => {
                return Err(err(
                    CsvProblem::Format,
                    format!("`{}` is not a number", fields[1]),
                    span.clone(),
                    "expected the measured light, a number",
                    "each row is a gray level and its measured light, e.g. `128,0.218`",
                ));
            }
        };
        if let Some(first) = &where_[g] {
            let mut e = err(
                CsvProblem::Grays,
                format!("gray level {g} is given twice"),
                span.clone(),
                "second row for it",
                "the table has exactly one row for each gray level 0 … 255",
            );
            e.also = Some((first.clone(), "first row for it"));
            return Err(e);
        }
        light[g] = l;
        where_[g] = Some(span.clone());
    }
    let missing: Vec<usize> = (0..256).filter(|&g| where_[g].is_none()).collect();
    if !missing.is_empty() {
        let list: Vec<String> = missing.iter().take(8).map(|g| g.to_string()).collect();
        let more = if missing.len() > 8 { ", …" } else { "" };
        return Err(err(
            CsvProblem::Grays,
            format!(
                "the response table has {} rows, not 256: {} gray level{} missing ({}{more})",
                256 - missing.len(),
                missing.len(),
                if missing.len() == 1 { " is" } else { "s are" },
                list.join(", ")
            ),
            hspan.clone(),
            "this table",
            "the table has exactly one row for each gray level 0 … 255",
        ));
    }
    for g in 1..256 {
        if light[g] < light[g - 1] {
            let mut e = err(
                CsvProblem::NotMonotone,
                format!(
                    "the response falls from gray {} to {g} ({} to {})",
                    g - 1,
                    light[g - 1],
                    light[g]
                ),
                where_[g].clone().expect("every gray has a row"),
                "darker than the level below",
                "a projector's light never falls as gray rises: measure again (fixed exposure, averaged frames), or smooth the curve",
            );
            e.also = Some((
                where_[g - 1].clone().expect("every gray has a row"),
                "the level below",
            ));
            return Err(e);
        }
    }
    if light[255] <= light[0] {
        return Err(err(
            CsvProblem::NotMonotone,
            "the response is constant: gray 255 is no brighter than gray 0".into(),
            where_[255].clone().expect("every gray has a row"),
            "as dark as gray 0",
            "the table is the light measured for each gray level; it must rise",
        ));
    }
    let top = light[255];
    Ok(light.map(|l| l / top))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn csv(f: impl Fn(usize) -> f64) -> String {
        let mut s = String::from("gray,light\n");
        for g in 0..256 {
            s += &format!("{g},{}\n", f(g));
        }
        s
    }

    #[test]
    fn a_table_is_normalised_and_inverted_on_its_linear_interpolant() {
        let t = parse_csv(&csv(|g| 3.0 * (g as f64 / 255.0).powf(2.2) + 0.03)).unwrap();
        assert_eq!(t[255], 1.0);
        let r = Response::Table(Arc::new(t));
        for g in [0.0, 1.0, 17.0, 128.0, 254.0, 255.0] {
            let q = r.light(g, 255.0);
            assert!((r.level(q, 255.0) - g).abs() < 1e-9, "{g}");
        }
        // Between levels the curve is linear, so rounding picks the nearer light.
        let (a, b) = (r.light(100.0, 255.0), r.light(101.0, 255.0));
        assert!((r.level(0.49 * b + 0.51 * a, 255.0).round() - 100.0).abs() < 1e-12);
        assert!((r.level(0.51 * b + 0.49 * a, 255.0).round() - 101.0).abs() < 1e-12);
        // The 16-bit scale reads the same curve.
        assert!((r.light(257.0 * 100.5, 65535.0) - 0.5 * (a + b)).abs() < 1e-15);
        // Below the floor, gray 0; above 1, gray 255.
        assert_eq!(r.level(0.0, 255.0), 0.0);
        assert_eq!(r.level(2.0, 255.0), 255.0);
    }

    #[test]
    fn a_flat_dark_end_inverts_to_its_lowest_level() {
        let t = parse_csv(&csv(|g| if g < 10 { 0.5 } else { g as f64 / 20.0 })).unwrap();
        let r = Response::Table(Arc::new(t));
        assert_eq!(r.level(r.floor(), 255.0), 0.0);
        let q = r.light(10.5, 255.0);
        assert!((r.level(q, 255.0) - 10.5).abs() < 1e-9);
    }

    #[test]
    fn any_order_blank_lines_and_comments_are_accepted() {
        let mut s = String::from("# measured 2026-12-15\r\n Gray , Light \r\n\r\n");
        for g in (0..256).rev() {
            s += &format!("{g}, {}\r\n", g as f64);
        }
        let t = parse_csv(&s).unwrap();
        assert_eq!(t[51], 0.2);
    }

    #[test]
    fn bad_tables_name_their_line() {
        let good = csv(|g| g as f64);
        let e = parse_csv(&good.replace("\n7,7\n", "\n7,x\n")).unwrap_err();
        assert_eq!(e.problem, CsvProblem::Format);
        let text = good.replace("\n7,7\n", "\n7,x\n");
        assert_eq!(&text[e.at.clone()], "7,x");
        let e = parse_csv(&good.replace("\n7,7\n", "\n7,-7\n")).unwrap_err();
        assert_eq!(e.problem, CsvProblem::Negative);
        let e = parse_csv(&good.replace("\n7,7\n", "\n7,5\n")).unwrap_err();
        assert_eq!(e.problem, CsvProblem::NotMonotone);
        assert!(e.also.is_some());
        let e = parse_csv(&good.replace("\n7,7\n", "\n6,7\n")).unwrap_err();
        assert_eq!(e.problem, CsvProblem::Grays);
        assert!(e.message.contains("twice"), "{}", e.message);
        let e = parse_csv(&good.replace("\n7,7\n", "\n")).unwrap_err();
        assert!(e.message.contains("255 rows"), "{}", e.message);
        let e = parse_csv(&good.replace("gray,light", "g,l")).unwrap_err();
        assert_eq!(e.problem, CsvProblem::Format);
        let e = parse_csv(&csv(|_| 1.0)).unwrap_err();
        assert_eq!(e.problem, CsvProblem::NotMonotone);
        assert!(parse_csv("").is_err());
        assert!(parse_csv(&good.replace("\n7,7\n", "\n256,7\n")).is_err());
        assert!(parse_csv(&good.replace("\n7,7\n", "\n7,7,7\n")).is_err());
    }
}
