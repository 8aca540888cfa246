//! The resolved program: names bound, units converted (µm, rad, s), behaviours
//! turned into metrics with argument values. Later stages read only this.

pub use crate::geometry::Pose;
pub use crate::ir::{Builtin, Code, Local, MetricKind};
use crate::source::Span;
use crate::units::Dim;
pub use sc::MapKind;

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
    /// `law` items about this metric, in the order written.
    pub laws: Vec<Law>,
    pub span: Span,
}

/// A law a metric's robots obey (`law NAME: …`). Times are in units of `R / k`
/// (the metric's radius or scale over the speed calibration); codes read the
/// metric's parameters.
#[derive(Clone, Debug)]
pub struct Law {
    pub kind: LawKind,
    /// What the user wrote after the colon.
    pub text: String,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub enum LawKind {
    Returns(Code),
    Period(Code),
    /// `period across y`: the exact period of rays in the metric's profile along the
    /// local axis (`Local::X` or `Local::Y`), which is all the metric depends on.
    PeriodAcross(Local),
    /// `period across rho`: the exact period of meridional rays (in a plane
    /// through the local z axis) in the metric's profile across that axis, the
    /// metric being a function of the distance from it.
    PeriodAcrossAxis,
    /// An angle in rad.
    Turns(Code),
    Converges,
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
    /// How it moves in time (`at (-1 mm + 2 um/s * t, 0)`, `rotate (10 deg/s * t)`);
    /// static by default. The fields above are its values at `at_s`.
    pub motion: super::time::Motion,
    /// The time this placement shows, s: a metric body that reads `t` is bound to
    /// it (0 unless it is a snapshot, `time::placed_at`).
    pub at_s: f64,
    pub span: Span,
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
    /// Each motor's photovoltaic cell (`sensor 40 um`); `None`: point motors.
    pub sensor: Option<Sensor>,
    /// The field's robot population (`robot vary …`), drawn in blocks with `samples`.
    pub variation: Variation,
    pub noise: Noise,
}

/// Standard deviations of a robot population (`vary …`); `None`: not given (a
/// verify block's own `vary` overrides the field's quantity by quantity).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Variation {
    /// Relative (0.1 for `10 %`): speed calibration, motor separation, sensor size.
    pub speed: Option<f64>,
    pub width: Option<f64>,
    pub sensor: Option<f64>,
    /// rad.
    pub heading: Option<f64>,
    /// µm, on each axis.
    pub start: Option<f64>,
    /// Relative mismatch of the two motors (left `1 + e/2`, right `1 - e/2`).
    pub turn_bias: Option<f64>,
}

impl Variation {
    /// `self` where given, else `base`.
    pub fn over(self, base: Variation) -> Variation {
        Variation {
            speed: self.speed.or(base.speed),
            width: self.width.or(base.width),
            sensor: self.sensor.or(base.sensor),
            heading: self.heading.or(base.heading),
            start: self.start.or(base.start),
            turn_bias: self.turn_bias.or(base.turn_bias),
        }
    }
}

/// Diffusion of a robot population (`noise …`); `None`: not given.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Noise {
    /// Rotational diffusion D_r, rad^2/s: heading variance 2 D_r t.
    pub rotation: Option<f64>,
    /// Translational diffusion D, µm^2/s: per-axis variance 2 D t.
    pub position: Option<f64>,
}

impl Noise {
    pub fn over(self, base: Noise) -> Noise {
        Noise {
            rotation: self.rotation.or(base.rotation),
            position: self.position.or(base.position),
        }
    }
}

/// The shape of a motor's photovoltaic cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SensorShape {
    /// A square of side `size_um`, its sides along and across the heading.
    Square,
    /// A disk of diameter `size_um`.
    Disk,
}

impl SensorShape {
    pub fn name(self) -> &'static str {
        match self {
            SensorShape::Square => "square",
            SensorShape::Disk => "disk",
        }
    }
}

/// A motor's photovoltaic cell: the motor's drive follows the mean light over it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sensor {
    pub shape: SensorShape,
    /// Side (square) or diameter (disk), µm; positive.
    pub size_um: f64,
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
    /// The projector optics' point spread on the sample: a Gaussian of this sigma
    /// (µm); 0: sharp.
    pub blur_um: f64,
    /// `response "lut.csv"`: the path as written and the measured light of each gray
    /// level, normalised to gray 255; it replaces `gamma` and `floor`.
    pub response: Option<(String, std::sync::Arc<[f64; 256]>)>,
    /// `flatfield "flat.png"`: the path as written and the measured illumination.
    pub flatfield: Option<(String, std::sync::Arc<crate::projector::FlatField>)>,
    pub dither: crate::projector::Dither,
}

impl Projector {
    /// The gray-to-light curve: the measured table if given, else the power law.
    pub fn response(&self) -> crate::projector::Response {
        match &self.response {
            Some((_, t)) => crate::projector::Response::Table(t.clone()),
            None => crate::projector::Response::Power {
                gamma: self.gamma,
                floor: self.floor,
            },
        }
    }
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
    /// `at most P %`, `at most N`.
    AtMostFraction(f64),
    AtMostCount(u64),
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
    /// `arrive within D` (`by T`: no later than `by_s` seconds after the start).
    Arrive {
        within_um: f64,
        target: [f64; 2],
        by_s: Option<f64>,
    },
    /// `visit P within D then visit Q within E …`: comes within each distance of
    /// each point at some time, in this order.
    Visit {
        stops: Vec<Visit>,
    },
    /// `no collision within D`: no two robots of the block (judged on the same
    /// field) come within D of each other at the same time. Robots do not
    /// interact; this judges the design.
    NoCollision {
        within_um: f64,
    },
    NoWallContact,
    Turned {
        angle: f64,
        tol: f64,
    },
    Returns {
        tol_um: f64,
    },
    Period {
        period_s: f64,
        tol_s: f64,
    },
    LeavesFrame,
    LeavesBy(Exit),
}

/// One stop of a `visit … then …` chain.
#[derive(Clone, Debug, PartialEq)]
pub struct Visit {
    pub point: [f64; 2],
    pub within_um: f64,
    pub span: Span,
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
    /// `with confidence 95 %` (0.95): pass only when the Wilson interval at this
    /// level lies above the `at least` fraction. Only in blocks with `samples`.
    pub confidence: Option<f64>,
    /// `arrive` without `of` when the rally is placed at `virtual (u, v)` in a region:
    /// (region index, the virtual point). Its frame point is known only once the
    /// region is mapped, so the target in `kind` is NaN until the place stage carries
    /// the point through the map (`place::targets`).
    pub virtual_target: Option<(usize, [f64; 2])>,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct Verify {
    pub name: Option<String>,
    pub model: Model,
    pub groups: Vec<RobotGroup>,
    pub expects: Vec<Expect>,
    /// The population drawn from: the block's `vary`/`noise` over the field's.
    pub variation: Variation,
    pub noise: Noise,
    /// `samples N`: draws per start, judged instead of the nominal robots.
    pub samples: Option<usize>,
    /// Hash of the program's text, the field's name and the block's index: the
    /// root of every sample's random stream (with `seed`).
    pub stream: u64,
    /// `--seed N` (0 by default).
    pub seed: u64,
    /// `--partition K/N`: this run draws the samples whose ordinal (start, then
    /// sample) is `K - 1` modulo `N`, and its report is partial; `None`: all of them.
    pub partition: Option<[u64; 2]>,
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
    /// Phases, moving parts and frames (`resolve::time`); `None`: a static field,
    /// which every stage treats as it always has.
    pub timeline: Option<super::time::Timeline>,
    pub span: Span,
}

/// Everything one root file defines, ready for the later stages.
#[derive(Clone, Debug, Default)]
pub struct Program {
    pub metrics: Vec<Metric>,
    pub fields: Vec<Field>,
    /// `volume` items: 3D fields.
    pub volumes: Vec<super::volume::Volume>,
}

impl Field {
    /// The frame's pixel grid: the one mapping between pixels and µm.
    pub fn pixel_grid(&self) -> sc::Grid {
        sc::Grid {
            x0: self.extent_um[0],
            y1: self.extent_um[3],
            pixel: self.pixel_um,
            width: self.width_px as usize,
            height: self.height_px as usize,
        }
    }
}
