//! The syntax tree: what was written, with a byte span on every node.

pub use crate::ir::{BinOp, MetricKind};
use crate::source::Span;
use crate::units::Unit;

#[derive(Clone, Debug)]
pub struct Ident {
    pub name: String,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct Expr {
    pub kind: ExprKind,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub enum ExprKind {
    /// A literal, with its unit if written (`1.2 mm`). The text is kept for diagnostics.
    Number {
        value: f64,
        unit: Option<(Unit, Span)>,
    },
    Var(Ident),
    Call {
        name: Ident,
        args: Vec<Expr>,
    },
    Neg(Box<Expr>),
    Binary {
        op: BinOp,
        lhs: Box<Expr>,
        rhs: Box<Expr>,
    },
}

/// `(x, y) UNIT`, or `virtual (u, v)` for a region's virtual coordinates;
/// `(x, y, z) UNIT` in a volume.
#[derive(Clone, Debug)]
pub struct Point {
    pub x: Expr,
    pub y: Expr,
    /// The third coordinate, if written (volumes only).
    pub z: Option<Box<Expr>>,
    pub unit: Option<(Unit, Span)>,
    pub is_virtual: bool,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct Module {
    pub items: Vec<Item>,
}

#[derive(Clone, Debug)]
pub enum Item {
    Use(Use),
    Let(Let),
    Metric(MetricDef),
    Law(LawDef),
    Behaviour(BehaviourDef),
    Field(FieldDecl),
    /// `volume NAME { … }`: a 3D field. Its statements are field statements (the
    /// grammar admits only those a volume has, plus `box` and `voxel`).
    Volume(FieldDecl),
}

#[derive(Clone, Debug)]
pub struct Use {
    pub target: UseTarget,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub enum UseTarget {
    /// `use lenses`: a library module, searched for.
    Module(Ident),
    /// `use "path.stm"`: relative to the using file.
    Path { path: String, span: Span },
}

#[derive(Clone, Debug)]
pub struct Let {
    pub name: Ident,
    pub value: Expr,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct Param {
    pub name: Ident,
    pub ty: Option<Ident>,
}

#[derive(Clone, Debug)]
pub struct MetricDef {
    pub name: Ident,
    pub params: Vec<Param>,
    pub kind: MetricKind,
    pub body: Expr,
    pub footprint: Option<Expr>,
    pub span: Span,
}

/// `law METRIC: …`: what a metric's robots must do, checked in every report.
#[derive(Clone, Debug)]
pub struct LawDef {
    pub metric: Ident,
    pub kind: LawKind,
    /// The law's text after the colon, for the laws table.
    pub text: String,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub enum LawKind {
    /// `returns after T`: back at the start pose after `T R / k`.
    Returns(Expr),
    /// `period T`: oscillates with period `T R / k`.
    Period(Expr),
    /// `period across y`: oscillates across the local axis named (`x` or `y`; `rho`
    /// across the local z axis) with the exact period of a ray in the metric's
    /// profile along it.
    PeriodAcross(Ident),
    /// `turns A`: a lens of the metric turns every robot that crosses it by `A`.
    Turns(Expr),
    /// `converges`: robots converge on the centre as `r0 exp(-k t cos a0 / R)`,
    /// arriving iff they start heading within 90 degrees of it.
    Converges,
}

#[derive(Clone, Debug)]
pub enum PatternItem {
    Word(Ident),
    Slot { name: Ident, ty: Ident },
}

#[derive(Clone, Debug)]
pub struct BehaviourDef {
    pub name: Ident,
    pub pattern: Vec<PatternItem>,
    /// The metric it stands for, with arguments in terms of the slots.
    pub target: Ident,
    pub args: Vec<Expr>,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct FieldDecl {
    pub name: Ident,
    pub stmts: Vec<FieldStmt>,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct Quantity {
    pub value: f64,
    pub unit: Option<(Unit, Span)>,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub enum Origin {
    Center,
    BottomLeft,
    TopLeft,
    Point(Point),
}

#[derive(Clone, Debug)]
pub struct KeyValue {
    pub key: Ident,
    /// A word between key and value: the shape in `sensor square 40 um`, `fwhm` in
    /// `blur fwhm 20 um`.
    pub qualifier: Option<Ident>,
    pub value: Expr,
}

/// A projector option naming a measurement or a quantisation mode.
#[derive(Clone, Debug)]
pub enum CalibrationOpt {
    /// `response "lut.csv"` or `flatfield "flat.png"`: the key, the path as written
    /// and the span of the string (quotes included).
    File {
        key: Ident,
        path: String,
        span: Span,
    },
    /// `dither MODE`.
    Dither { key: Ident, mode: Ident },
}

#[derive(Clone, Debug)]
pub enum White {
    Max,
    Percentile(Expr),
    Value(Expr),
}

#[derive(Clone, Debug)]
pub enum FieldStmt {
    Frame {
        w: Quantity,
        h: Quantity,
        span: Span,
    },
    Pixel {
        size: Expr,
        span: Span,
    },
    Origin {
        origin: Origin,
        span: Span,
    },
    Robot {
        opts: Vec<KeyValue>,
        /// `vary …` and `noise …` in the robot statement: the field's population.
        vary: Vec<VaryItem>,
        noise: Vec<NoiseItem>,
        span: Span,
    },
    Background {
        value: Expr,
        span: Span,
    },
    Projector {
        opts: Vec<KeyValue>,
        white: Option<(White, Span)>,
        /// `response`, `flatfield` and `dither`, in the order written.
        calibration: Vec<CalibrationOpt>,
        span: Span,
    },
    Place(Placement),
    Region(RegionDef),
    Verify(VerifyDef),
    /// `box W x D x H` (volumes only).
    Box {
        sides: [Quantity; 3],
        span: Span,
    },
    /// `voxel SIZE` (volumes only).
    Voxel {
        size: Expr,
        span: Span,
    },
    /// `phase NAME [for D] { … }`.
    Phase(PhaseDef),
    /// `fade D`, between two phases.
    Fade {
        duration: Expr,
        span: Span,
    },
    /// `cycle { phase … fade … phase … }`: its phases repeat.
    Cycle {
        items: Vec<FieldStmt>,
        span: Span,
    },
    /// `frames RATE per UNIT [for T]` (`UNIT` a time unit: `s`, `min`).
    Frames {
        rate: Expr,
        per: Ident,
        until: Option<Expr>,
        span: Span,
    },
}

/// `phase NAME [for D] { placements }` in a field, or `phase NAME { … }` in a
/// region (no `for`: the timing is the field's).
#[derive(Clone, Debug)]
pub struct PhaseDef {
    pub name: Ident,
    pub duration: Option<Expr>,
    pub placements: Vec<Placement>,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub enum PhraseItem {
    Word(Ident),
    Arg(PhraseArg),
}

#[derive(Clone, Debug)]
pub enum PhraseArg {
    Expr(Expr),
    Point(Point),
}

impl PhraseArg {
    pub fn span(&self) -> Span {
        match self {
            PhraseArg::Expr(e) => e.span,
            PhraseArg::Point(p) => p.span,
        }
    }
}

#[derive(Clone, Debug)]
pub enum Phrase {
    /// `turn 90 deg in lens`
    Words(Vec<PhraseItem>),
    /// `kim(90 deg)`: a metric placed directly.
    Call { name: Ident, args: Vec<Expr> },
}

#[derive(Clone, Debug)]
pub enum PlaceOpt {
    At(Point),
    Radius(Expr),
    Scale(Expr),
    Rotate(Expr),
    Compose,
    /// `axis (ax, ay, az)`: a volume placement's local z axis.
    Axis(Point),
}

#[derive(Clone, Debug)]
pub struct Placement {
    /// `lens NAME:` placements are lenses; the others fill the frame or region.
    pub lens: Option<Ident>,
    pub phrase: Phrase,
    pub phrase_span: Span,
    /// The phrase's tokens, canonically spaced (for reports).
    pub phrase_text: String,
    pub opts: Vec<(PlaceOpt, Span)>,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub enum MapSpec {
    Disk,
    Strip(Vec<(u64, Span)>),
    Rectangle(Vec<(u64, Span)>),
}

#[derive(Clone, Debug)]
pub enum RegionStmt {
    /// `exit NAME: side I`: the side from vertex I to I + 1 is open.
    Exit {
        name: Ident,
        side: (u64, Span),
        span: Span,
    },
    Boundary {
        points: Vec<Point>,
        unit: Option<(Unit, Span)>,
        span: Span,
    },
    Map {
        spec: MapSpec,
        span: Span,
    },
    /// `phase NAME { … }`: virtual placements during the field's phase NAME.
    Phase(PhaseDef),
    Place(Placement),
}

#[derive(Clone, Debug)]
pub struct RegionDef {
    pub name: Ident,
    pub stmts: Vec<RegionStmt>,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub enum Layout {
    At(Point),
    Line(Point, Point),
    Grid {
        nx: (u64, Span),
        ny: (u64, Span),
        /// `grid NX x NY x NZ`: a volume's grid through its box.
        nz: Option<(u64, Span)>,
        from: Point,
        to: Point,
    },
}

#[derive(Clone, Debug)]
pub enum RobotClause {
    Heading(Expr),
    /// `elevation B`: above the xy-plane (volumes only).
    Elevation(Expr),
    Spread(Expr),
    For(Expr),
}

#[derive(Clone, Debug)]
pub struct RobotSet {
    pub count: Option<(u64, Span)>,
    pub layout: Layout,
    pub clauses: Vec<(RobotClause, Span)>,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub enum Quantifier {
    All,
    None,
    AtLeast(Expr),
    AtMost(Expr),
}

#[derive(Clone, Debug)]
pub enum Expectation {
    Arrive {
        within: Option<Expr>,
        of: Option<Point>,
        /// `by T`.
        by: Option<Expr>,
    },
    /// `visit P within D then visit Q within E …`.
    Visit(Vec<VisitStop>),
    /// `no collision within D`.
    NoCollision {
        within: Expr,
    },
    NoWallContact,
    Turned {
        angle: Expr,
        tol: Expr,
    },
    Returns {
        tol: Expr,
    },
    Period {
        period: Expr,
        tol: Expr,
    },
    LeavesFrame,
    /// `leaves volume`.
    LeavesVolume,
    LeavesBy(Ident),
}

/// One `visit P within D` of a chain.
#[derive(Clone, Debug)]
pub struct VisitStop {
    pub point: Point,
    pub within: Expr,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct Expect {
    /// `on field` / `on image`: judge on one of them only.
    pub on: Option<(String, Span)>,
    pub quantifier: Option<(Quantifier, Span)>,
    pub what: Expectation,
    /// The statement's tokens, canonically spaced (for reports).
    pub text: String,
    /// `with confidence 95 %`, and the clause's span.
    pub confidence: Option<(Expr, Span)>,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub enum VerifyStmt {
    Robots(RobotSet),
    Model { name: Ident, span: Span },
    Expect(Expect),
    Vary { items: Vec<VaryItem>, span: Span },
    Noise { items: Vec<NoiseItem>, span: Span },
    Samples { count: (u64, Span), span: Span },
}

/// `speed 10 %` in `vary …`: a quantity's standard deviation.
#[derive(Clone, Debug)]
pub struct VaryItem {
    /// `speed`, `width`, `sensor`, `heading`, `start` or `turn bias`.
    pub key: Ident,
    pub value: Expr,
    pub span: Span,
}

/// `rotation 3e-5 rad^2/s` in `noise …`: a diffusion constant.
#[derive(Clone, Debug)]
pub struct NoiseItem {
    /// `rotation` or `position`.
    pub key: Ident,
    pub value: f64,
    pub value_span: Span,
    /// As written, e.g. `rad^2/s`.
    pub unit: Ident,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct VerifyDef {
    pub name: Option<Ident>,
    pub stmts: Vec<VerifyStmt>,
    pub span: Span,
}
