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
            "%" => Unit::Percent,
            _ => return None,
        })
    }

    pub fn dim(self) -> Dim {
        match self {
            Unit::Nm | Unit::Um | Unit::Mm | Unit::M | Unit::Px => Dim::LENGTH,
            Unit::Deg | Unit::Rad => Dim::ANGLE,
            Unit::S | Unit::Min => Dim::TIME,
            Unit::UmPerS | Unit::MmPerS => Dim::SPEED,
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
            (1, 0) => "a length".into(),
            (0, 1) => "a time".into(),
            (1, -1) => "a speed".into(),
            (l, t) => {
                let mut s = String::from("a quantity of dimension");
                if l != 0 {
                    s += &format!(" length^{l}");
                }
                if t != 0 {
                    s += &format!(" time^{t}");
                }
                s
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
            _ => "",
        }
    }
}
