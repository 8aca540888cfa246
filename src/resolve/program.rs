//! The resolved program: names bound, units converted (µm, rad, s), behaviours
//! turned into metrics with argument values. Later stages read only this.

use crate::parse::ast::{BinOp, MetricKind};
use crate::source::Span;
use crate::units::Dim;

/// Lens-local coordinates a metric body may use, in units of the lens radius (scale).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Local {
    R,
    X,
    Y,
    Phi,
}

/// Mathematical functions the core knows. Optics lives in `lib/*.stm`.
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

    /// Value of the function on plain numbers.
    pub fn apply(self, a: &[f64]) -> f64 {
        crate::eval::tape::call(self, a)
    }
}

/// A typed, resolved expression. `Param(i)` is the i-th metric parameter (or
/// behaviour slot, while a behaviour's arguments are being evaluated).
#[derive(Clone, Debug, PartialEq)]
pub enum Code {
    Const(f64),
    Local(Local),
    Param(u16),
    Neg(Box<Code>),
    Bin(BinOp, Box<Code>, Box<Code>),
    Call(Builtin, Vec<Code>),
}

impl Code {
    /// Evaluate on plain numbers (locals as `[r, x, y, phi]`).
    pub fn eval(&self, locals: &[f64; 4], params: &[f64]) -> f64 {
        match self {
            Code::Const(v) => *v,
            Code::Local(l) => locals[*l as usize],
            Code::Param(i) => params.get(*i as usize).copied().unwrap_or(f64::NAN),
            Code::Neg(a) => -a.eval(locals, params),
            Code::Bin(op, a, b) => {
                crate::eval::tape::binary(*op, a.eval(locals, params), b.eval(locals, params))
            }
            Code::Call(f, args) => {
                let vals: Vec<f64> = args.iter().map(|a| a.eval(locals, params)).collect();
                f.apply(&vals)
            }
        }
    }

    pub fn uses_locals(&self) -> bool {
        match self {
            Code::Local(_) => true,
            Code::Const(_) | Code::Param(_) => false,
            Code::Neg(a) => a.uses_locals(),
            Code::Bin(_, a, b) => a.uses_locals() || b.uses_locals(),
            Code::Call(_, args) => args.iter().any(Code::uses_locals),
        }
    }
}

/// Where a metric differs from the background.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Footprint {
    /// No rim: fills the frame or the region's virtual domain.
    Whole,
    /// `within r < R0`: a disk of R0 radii.
    Disk(f64),
    /// `within abs(y) < H`: a channel along the local x axis.
    Band(f64),
}

#[derive(Clone, Debug)]
pub struct Metric {
    pub name: String,
    pub params: Vec<(String, Dim)>,
    pub kind: MetricKind,
    pub body: Code,
    pub footprint: Footprint,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct Placed {
    /// The lens name for `lens NAME:` placements.
    pub name: Option<String>,
    pub is_lens: bool,
    pub metric: usize,
    pub args: Vec<f64>,
    /// What the user wrote, e.g. `turn 90 deg in lens`.
    pub text: String,
    /// Centre: µm in the frame, or virtual coordinates inside a region.
    pub centre: [f64; 2],
    pub centre_is_virtual: bool,
    /// Radius (lens) or scale (whole-field): µm, or virtual units inside a region.
    pub size: f64,
    pub rotation: f64,
    pub compose: bool,
    pub footprint: Footprint,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MapKind {
    Disk,
    Strip { ends: (usize, usize) },
    Rectangle { corners: [usize; 4] },
}

/// An open side of a region's polygon.
#[derive(Clone, Debug)]
pub struct RegionExit {
    pub name: String,
    /// The side from vertex `side` to `side + 1`.
    pub side: usize,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct Region {
    pub name: String,
    pub polygon: Vec<[f64; 2]>,
    pub vertex_spans: Vec<Span>,
    pub map: MapKind,
    /// The `map to …` statement, if written.
    pub map_span: Option<Span>,
    pub exits: Vec<RegionExit>,
    pub placements: Vec<Placed>,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct RobotSpec {
    pub width_um: f64,
    pub speed_um_per_s: f64,
    pub min_turn_radius_um: Option<f64>,
    pub saturation: Option<f64>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum White {
    /// The brightest pixel centre shows white.
    Max,
    /// This percentile of pixel intensities shows white; brighter pixels clip.
    Percentile(f64),
    /// This intensity shows white.
    Value(f64),
}

#[derive(Clone, Debug)]
pub struct Projector {
    pub gamma: f64,
    pub floor: f64,
    pub white: White,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    pub x: f64,
    pub y: f64,
    pub heading: f64,
}

#[derive(Clone, Debug)]
pub struct RobotGroup {
    pub starts: Vec<Pose>,
    pub duration_s: f64,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Model {
    Finite,
    Geodesic,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Judged {
    Both,
    Field,
    Image,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Quantifier {
    All,
    None,
    AtLeastFraction(f64),
    AtLeastCount(u64),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Edge {
    Left,
    Right,
    Top,
    Bottom,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ExpectKind {
    Arrive { within_um: f64, target: [f64; 2] },
    NoWallContact,
    Turned { angle: f64, tol: f64 },
    Returns { tol_um: f64 },
    Period { period_s: f64, tol_s: f64 },
    LeavesFrame,
    LeavesBy(Exit),
}

/// Where a robot may leave: an edge of the frame or a region's open side.
#[derive(Clone, Debug, PartialEq)]
pub enum Exit {
    Edge(Edge),
    Region { region: usize, exit: usize },
}

#[derive(Clone, Debug)]
pub struct Expect {
    pub text: String,
    /// Judge on the analytic field only, the image only, or (default) both.
    pub on: Judged,
    pub quantifier: Quantifier,
    pub kind: ExpectKind,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct Verify {
    pub name: Option<String>,
    pub model: Model,
    pub groups: Vec<RobotGroup>,
    pub expects: Vec<Expect>,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct Field {
    pub name: String,
    pub width_px: u32,
    pub height_px: u32,
    pub pixel_um: f64,
    /// `[x0, x1, y0, y1]` in µm.
    pub extent_um: [f64; 4],
    pub robot: RobotSpec,
    pub background: f64,
    /// The `background` statement, if written.
    pub background_span: Option<Span>,
    pub projector: Projector,
    pub placements: Vec<Placed>,
    pub regions: Vec<Region>,
    pub verifies: Vec<Verify>,
    pub span: Span,
}

/// Everything one root file defines, ready for the later stages.
#[derive(Clone, Debug, Default)]
pub struct Program {
    pub metrics: Vec<Metric>,
    pub fields: Vec<Field>,
}
