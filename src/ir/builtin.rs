//! The mathematical functions the core knows. Optics lives in `lib/*.stm`.

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Builtin {
    Sqrt,
    Exp,
    Ln,
    Pow,
    Sin,
    Cos,
    Tan,
    Atan2,
    Acosh,
    Abs,
    Min,
    Max,
    Clamp,
    /// The exact constant-deflection lens index `deflection(theta, r)`.
    Deflection,
}

impl Builtin {
    pub const ALL: [(&'static str, Builtin); 14] = [
        ("sqrt", Builtin::Sqrt),
        ("exp", Builtin::Exp),
        ("ln", Builtin::Ln),
        ("pow", Builtin::Pow),
        ("sin", Builtin::Sin),
        ("cos", Builtin::Cos),
        ("tan", Builtin::Tan),
        ("atan2", Builtin::Atan2),
        ("acosh", Builtin::Acosh),
        ("abs", Builtin::Abs),
        ("min", Builtin::Min),
        ("max", Builtin::Max),
        ("clamp", Builtin::Clamp),
        ("deflection", Builtin::Deflection),
    ];

    pub fn lookup(name: &str) -> Option<Builtin> {
        Builtin::ALL
            .iter()
            .find(|(n, _)| *n == name)
            .map(|&(_, b)| b)
    }

    pub fn name(self) -> &'static str {
        Builtin::ALL
            .iter()
            .find(|(_, b)| *b == self)
            .map_or("?", |(n, _)| n)
    }

    pub fn arity(self) -> usize {
        match self {
            Builtin::Pow | Builtin::Atan2 | Builtin::Min | Builtin::Max | Builtin::Deflection => 2,
            Builtin::Clamp => 3,
            _ => 1,
        }
    }
}
