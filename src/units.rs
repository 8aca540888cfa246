//! Units and dimensions. Internally lengths are µm, angles radians, times seconds.

use std::fmt;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unit {
    Nm,
    Um,
    Mm,
    M,
    Px,
    Deg,
    Rad,
    S,
    Min,
    UmPerS,
    MmPerS,
    MPerS,
    UmPerMin,
    MmPerMin,
    DegPerS,
    RadPerS,
    Percent,
}

impl Unit {
    pub fn parse(text: &str) -> Option<Unit> {
        Some(match text {
            "nm" => Unit::Nm,
            "um" | "µm" => Unit::Um,
            "mm" => Unit::Mm,
            "m" => Unit::M,
            "px" => Unit::Px,
            "deg" => Unit::Deg,
            "rad" => Unit::Rad,
            "s" => Unit::S,
            "min" => Unit::Min,
            "um/s" | "µm/s" => Unit::UmPerS,
            "mm/s" => Unit::MmPerS,
            "m/s" => Unit::MPerS,
            "um/min" | "µm/min" => Unit::UmPerMin,
            "mm/min" => Unit::MmPerMin,
            "deg/s" => Unit::DegPerS,
            "rad/s" => Unit::RadPerS,
            "%" => Unit::Percent,
            _ => return None,
        })
    }

    pub fn dim(self) -> Dim {
        match self {
            Unit::Nm | Unit::Um | Unit::Mm | Unit::M | Unit::Px => Dim::LENGTH,
            Unit::Deg | Unit::Rad => Dim::ANGLE,
            Unit::S | Unit::Min => Dim::TIME,
            Unit::UmPerS | Unit::MmPerS | Unit::MPerS | Unit::UmPerMin | Unit::MmPerMin => {
                Dim::SPEED
            }
            Unit::DegPerS | Unit::RadPerS => Dim::ANGULAR_SPEED,
            Unit::Percent => Dim::NONE,
        }
    }

    /// Factor to internal units; `px` needs the field's pixel size in µm.
    pub fn factor(self, pixel_um: Option<f64>) -> Option<f64> {
        Some(match self {
            Unit::Nm => 1e-3,
            Unit::Um => 1.0,
            Unit::Mm => 1e3,
            Unit::M => 1e6,
            Unit::Px => pixel_um?,
            Unit::Deg => std::f64::consts::PI / 180.0,
            Unit::Rad => 1.0,
            Unit::S => 1.0,
            Unit::Min => 60.0,
            Unit::UmPerS => 1.0,
            Unit::MmPerS => 1e3,
            Unit::MPerS => 1e6,
            Unit::UmPerMin => 1.0 / 60.0,
            Unit::MmPerMin => 1e3 / 60.0,
            Unit::DegPerS => std::f64::consts::PI / 180.0,
            Unit::RadPerS => 1.0,
            Unit::Percent => 0.01,
        })
    }
}

impl fmt::Display for Unit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Unit::Nm => "nm",
            Unit::Um => "um",
            Unit::Mm => "mm",
            Unit::M => "m",
            Unit::Px => "px",
            Unit::Deg => "deg",
            Unit::Rad => "rad",
            Unit::S => "s",
            Unit::Min => "min",
            Unit::UmPerS => "um/s",
            Unit::MmPerS => "mm/s",
            Unit::MPerS => "m/s",
            Unit::UmPerMin => "um/min",
            Unit::MmPerMin => "mm/min",
            Unit::DegPerS => "deg/s",
            Unit::RadPerS => "rad/s",
            Unit::Percent => "%",
        })
    }
}

/// Powers of length and time; `angle` marks a dimensionless value that is an angle
/// (radians are dimensionless, but writing `rotate 90` without a unit is a mistake).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Dim {
    pub length: i8,
    pub time: i8,
    pub angle: bool,
}

impl Dim {
    pub const NONE: Dim = Dim {
        length: 0,
        time: 0,
        angle: false,
    };
    pub const ANGLE: Dim = Dim {
        length: 0,
        time: 0,
        angle: true,
    };
    pub const LENGTH: Dim = Dim {
        length: 1,
        time: 0,
        angle: false,
    };
    pub const TIME: Dim = Dim {
        length: 0,
        time: 1,
        angle: false,
    };
    pub const SPEED: Dim = Dim {
        length: 1,
        time: -1,
        angle: false,
    };
    /// `deg/s`, `rad/s`: an angle per time (`rotate (10 deg/s * t)`).
    pub const ANGULAR_SPEED: Dim = Dim {
        length: 0,
        time: -1,
        angle: true,
    };

    pub fn is_dimensionless(self) -> bool {
        self.length == 0 && self.time == 0
    }

    /// Same powers of length and time (angles and plain numbers mix).
    pub fn compatible(self, other: Dim) -> bool {
        self.length == other.length && self.time == other.time
    }

    pub fn times(self, other: Dim) -> Dim {
        Dim {
            length: self.length.saturating_add(other.length),
            time: self.time.saturating_add(other.time),
            angle: self.angle || other.angle,
        }
    }

    pub fn over(self, other: Dim) -> Dim {
        Dim {
            length: self.length.saturating_sub(other.length),
            time: self.time.saturating_sub(other.time),
            angle: self.angle && !other.angle,
        }
    }

    pub fn powi(self, n: i8) -> Dim {
        Dim {
            length: self.length.saturating_mul(n),
            time: self.time.saturating_mul(n),
            angle: self.angle && n == 1,
        }
    }

    /// What users call it, for messages: "a length", "an angle".
    pub fn describe(self) -> String {
        match (self.length, self.time) {
            (0, 0) if self.angle => "an angle".into(),
            (0, 0) => "a plain number".into(),
            (0, 1) if !self.angle => "a time".into(),
            (1, 0) if !self.angle => "a length".into(),
            (1, -1) if !self.angle => "a speed".into(),
            (0, -1) if self.angle => "an angular speed".into(),
            (l, t) => {
                let power = |name: &str, p: i8| match p {
                    0 => None,
                    1 => Some(name.to_string()),
                    p => Some(format!("{name}^{p}")),
                };
                let parts: Vec<String> = [
                    self.angle.then(|| "angle".to_string()),
                    power("length", l),
                    power("time", t),
                ]
                .into_iter()
                .flatten()
                .collect();
                format!("a quantity of dimension {}", parts.join(" × "))
            }
        }
    }

    /// A unit users could write for this dimension, for help texts.
    pub fn example_unit(self) -> &'static str {
        match (self.length, self.time) {
            (0, 0) if self.angle => "deg",
            (1, 0) => "um",
            (0, 1) => "s",
            (1, -1) => "um/s",
            (0, -1) if self.angle => "deg/s",
            _ => "",
        }
    }
}

/// A number for a message: compact whatever its magnitude. Six significant digits
/// between 1e-4 and 1e6 (`2721.32`, `0.5`, `3`), scientific notation beyond
/// (`1e-300`, `2.5e+12`), never hundreds of digits.
pub fn show(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-4..1e6).contains(&a) {
        let decimals = (5 - a.log10().floor() as i32).max(0) as usize;
        trim_zeros(format!("{v:.decimals$}"))
    } else {
        let s = format!("{v:.4e}");
        let (mantissa, exponent) = s.split_once('e').unwrap_or((&s, "0"));
        let exponent = exponent.parse::<i32>().unwrap_or(0);
        let sign = if exponent > 0 { "+" } else { "" };
        format!("{}e{sign}{exponent}", trim_zeros(mantissa.to_string()))
    }
}

/// `{:.N}` for ordinary values, [`show`] where fixed notation would be unreadable
/// (beyond 1e6, or so small that N decimals would show zero).
pub fn fixed(v: f64, decimals: usize) -> String {
    let a = v.abs();
    if v != 0.0 && v.is_finite() && (a >= 1e6 || a < 0.5 * 10f64.powi(-(decimals as i32))) {
        show(v)
    } else {
        format!("{v:.decimals$}")
    }
}

/// A fraction as a percentage with the digits that matter: `12.50 %`, `0.003 %`
/// (never `0.00 %` for a fraction that is not zero, never `100.00 %` for one below 1).
pub fn percent(f: f64) -> String {
    let p = f * 100.0;
    if f <= 0.0 {
        "0 %".into()
    } else if f >= 1.0 {
        "100 %".into()
    } else if p >= 99.995 {
        "> 99.99 %".into()
    } else if p >= 0.01 {
        format!("{p:.2} %")
    } else {
        let decimals = (-p.log10()).ceil().max(0.0) as usize;
        format!("{} %", trim_zeros(format!("{p:.decimals$}")))
    }
}

fn trim_zeros(s: String) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::{Unit, fixed, percent, show};

    #[test]
    fn numbers_in_messages_are_compact() {
        assert_eq!(show(1e-300), "1e-300");
        assert_eq!(show(1e300), "1e+300");
        assert_eq!(show(-2.5e12), "-2.5e+12");
        assert_eq!(show(2721.31850482415), "2721.32");
        assert_eq!(show(0.5), "0.5");
        assert_eq!(show(3.0), "3");
        assert_eq!(show(0.0), "0");
        assert_eq!(show(1.0 / 3.0), "0.333333");
        assert_eq!(fixed(754.0, 3), "754.000");
        assert_eq!(fixed(1e300, 3), "1e+300");
        assert_eq!(fixed(1e-7, 3), "1e-7");
        assert!(show(f64::MAX).len() < 12, "{}", show(f64::MAX));
    }

    #[test]
    fn percentages_keep_significant_digits() {
        assert_eq!(percent(0.0), "0 %");
        assert_eq!(percent(1.0), "100 %");
        assert_eq!(percent(0.0039), "0.39 %");
        assert_eq!(percent(3e-5), "0.003 %");
        assert_eq!(percent(2.4e-5), "0.002 %");
        assert_eq!(percent(1.0 - 1e-6), "> 99.99 %");
        assert_ne!(percent(1e-9), "0.00 %");
    }

    #[test]
    fn speeds_have_the_usual_units() {
        assert_eq!(Unit::parse("m/s").unwrap().factor(None), Some(1e6));
        assert_eq!(
            Unit::parse("mm/min").unwrap().factor(None),
            Some(1e3 / 60.0)
        );
        assert_eq!(
            Unit::parse("um/min").unwrap().factor(None),
            Some(1.0 / 60.0)
        );
        for u in ["m/s", "mm/min", "um/min", "µm/min"] {
            assert_eq!(Unit::parse(u).unwrap().dim(), super::Dim::SPEED, "{u}");
        }
    }
}
