//! Every diagnostic's stable name. One variant per distinct problem; the string of
//! each (`Code::as_str`) is what users see and search for, so it never changes once
//! released. docs/diagnostics.md explains each one (a test keeps it complete).

use std::fmt;

macro_rules! codes {
    ($($(#[doc = $doc:literal])* $name:ident => $text:literal,)*) => {
        /// The kind of a diagnostic, e.g. [`Code::GammaOutOfRange`] (`stm::range::gamma`).
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        pub enum Code {
            $($(#[doc = $doc])* $name,)*
        }

        impl Code {
            /// Every code, in the order of docs/diagnostics.md.
            pub const ALL: &[Code] = &[$(Code::$name,)*];

            /// The stable machine-readable name, e.g. `stm::unknown-name::metric`.
            pub const fn as_str(self) -> &'static str {
                match self {
                    $(Code::$name => $text,)*
                }
            }
        }
    };
}

codes! {
    // Syntax (parse)
    /// The text does not follow the grammar.
    Syntax => "stm::syntax",
    /// A bracket or brace is never closed.
    Unclosed => "stm::unclosed",
    /// Brackets nest deeper than the parser allows.
    BracketsTooDeep => "stm::too-deep::brackets",
    /// Too many minus signs in a row.
    TooManyMinus => "stm::too-deep::minus",
    /// An expression nests too many operations.
    ExprTooDeep => "stm::too-deep::expression",

    // Files and modules
    /// The file is not valid UTF-8.
    Encoding => "stm::encoding",
    /// The program defines nothing.
    Empty => "stm::empty",
    /// A used file exists but cannot be read.
    Io => "stm::io",
    /// `use NAME` finds no module of that name.
    UnknownModule => "stm::unknown-module::name",
    /// `use "path"` finds no file there.
    UnknownPath => "stm::unknown-module::path",
    /// Modules use each other in a cycle.
    UseCycle => "stm::use-cycle",
    /// A used module defines a field.
    FieldInModule => "stm::field-in-module",

    // Names
    /// A name in an expression is not defined.
    UnknownName => "stm::unknown-name::variable",
    /// A called function does not exist.
    UnknownFunction => "stm::unknown-name::function",
    /// A placed or referenced metric does not exist.
    UnknownMetric => "stm::unknown-name::metric",
    /// A placement names no behaviour.
    UnknownBehaviour => "stm::unknown-name::behaviour",
    /// `leaves by NAME` names neither a frame edge nor a region's exit.
    UnknownExit => "stm::unknown-name::exit",

    // Duplicates
    /// A `let`, metric or behaviour name is defined twice.
    DuplicateDefinition => "stm::duplicate::definition",
    /// Two used modules both define the same name.
    DuplicateImport => "stm::duplicate::import",
    /// A metric declares a parameter twice.
    DuplicateParameter => "stm::duplicate::parameter",
    /// A behaviour is defined twice with the same words.
    DuplicateBehaviourForm => "stm::duplicate::behaviour-form",
    /// Two fields have the same name.
    DuplicateField => "stm::duplicate::field",
    /// Two regions of a field have the same name.
    DuplicateRegion => "stm::duplicate::region",
    /// Two lenses of a field have the same name.
    DuplicateLens => "stm::duplicate::lens",
    /// A statement or option that may appear once is given twice.
    DuplicateStatement => "stm::duplicate::statement",
    /// An exit has the name of a frame edge.
    ExitNamedLikeEdge => "stm::duplicate::edge-name",
    /// Two exits of a region share a name or a side.
    DuplicateExit => "stm::duplicate::exit",

    // Types
    /// A metric parameter has a type other than number or angle.
    ParamType => "stm::type::parameter",
    /// A behaviour slot has an unknown type.
    SlotType => "stm::type::slot",
    /// A behaviour names something that is not a metric.
    NotAMetric => "stm::type::not-metric",
    /// A behaviour slot that needs a point gets something else.
    NotAPoint => "stm::type::not-point",
    /// A comparison is used as a number.
    ComparisonAsValue => "stm::type::comparison",
    /// A `virtual` point where a frame point is needed.
    VirtualPointInFrame => "stm::type::virtual-point",

    // Units and dimensions
    /// An operator combines incompatible dimensions.
    UnitMismatch => "stm::unit::combine",
    /// A function or exponent needs a plain number.
    NotPlainNumber => "stm::unit::not-plain",
    /// A metric's body is not a plain number.
    MetricNotPlain => "stm::unit::metric-body",
    /// A quantity with a unit is raised to a non-integer power.
    NonIntegerPower => "stm::unit::power",
    /// The square root of a dimension that has none.
    SqrtDimension => "stm::unit::sqrt",
    /// A quantity that needs a unit has none.
    MissingUnit => "stm::unit::missing",
    /// A quantity has the wrong dimension (a time where a length is needed).
    WrongDimension => "stm::unit::dimension",
    /// `px` where no field's `pixel` size applies.
    PxWithoutPixel => "stm::unit::px",
    /// A frame side is neither a pixel count nor a length.
    FrameUnit => "stm::unit::frame",
    /// A unit is given both on a point (or polygon) and on its coordinates (or vertex).
    UnitGivenTwice => "stm::unit::twice",
    /// A polygon's vertices have no unit.
    PolygonWithoutUnit => "stm::unit::polygon",

    // Arity
    /// A metric gets the wrong number of arguments.
    MetricArity => "stm::arity::metric",
    /// A builtin function gets the wrong number of arguments.
    FunctionArity => "stm::arity::function",

    // Values
    /// A number literal is beyond double precision.
    LiteralOverflow => "stm::not-finite::literal",
    /// A `let` is not a finite number.
    LetNotFinite => "stm::not-finite::let",
    /// A constant evaluates to infinity or NaN.
    ValueNotFinite => "stm::not-finite::value",
    /// A point's coordinates are not finite.
    PointNotFinite => "stm::not-finite::point",
    /// A behaviour passes a non-finite value to its metric.
    BehaviourValueNotFinite => "stm::not-finite::behaviour",
    /// A value that must be constant depends on parameters.
    NotConstant => "stm::not-constant",

    // Metrics and behaviours
    /// A `within` clause is not a footprint.
    Footprint => "stm::footprint",
    /// A metric parameter named like a lens coordinate (`r`, `x`, `y`, `phi`, `z`),
    /// which the body would read instead.
    ParamIsCoordinate => "stm::metric::parameter-is-coordinate",
    /// A metric body reads a coordinate (`x`) while a `let` of that name is in
    /// scope: the coordinate is read (warning).
    LetIsCoordinate => "stm::metric::let-is-coordinate",
    /// A placement's words match no form of the behaviour.
    NoMatchingForm => "stm::behaviour",
    /// A law's time is not a plain number, or its turn not an angle.
    LawDimension => "stm::law::dimension",
    /// A `period across` law about a metric that is not a profile along that axis.
    LawProfile => "stm::law::profile",
    /// Simulated robots depart from a stated law by more than 10 %.
    LawBroken => "stm::law::broken",

    // Ranges
    /// A frame side is less than 1 pixel.
    FrameTooSmall => "stm::range::frame-small",
    /// A frame side is more than 8192 pixels.
    FrameTooLarge => "stm::range::frame-large",
    /// A pixel count is not a whole number.
    FractionalPixels => "stm::range::whole-pixels",
    /// The pixel size is not positive.
    PixelNotPositive => "stm::range::pixel",
    /// The pixel size is below what any projector can resolve (warning).
    PixelBelowResolution => "stm::range::pixel-resolution",
    /// The background intensity is not positive.
    BackgroundNotPositive => "stm::range::background",
    /// A robot's width, speed, turn radius, saturation or sensor is not positive.
    RobotNotPositive => "stm::range::robot",
    /// A robot's sensor shape is neither `square` nor `disk`.
    SensorShape => "stm::robot::sensor-shape",
    /// The projector blur is negative or wider than 100 pixels.
    BlurOutOfRange => "stm::range::blur",
    /// The projector gamma is outside 0.1 … 10.
    GammaOutOfRange => "stm::range::gamma",
    /// The projector floor is outside 0 … 1.
    FloorOutOfRange => "stm::range::floor",
    /// The white percentile is outside (0, 100] %.
    PercentileOutOfRange => "stm::range::percentile",
    /// The white intensity is not positive.
    WhiteNotPositive => "stm::range::white",
    /// A placement's radius or scale is not positive.
    SizeNotPositive => "stm::range::size",
    /// A footprint's size is not positive.
    FootprintNotPositive => "stm::range::footprint",
    /// A `robots` statement starts zero robots.
    ZeroRobots => "stm::range::zero-robots",
    /// A `robots` statement starts more than 100 000 robots.
    TooManyRobots => "stm::range::too-many-robots",
    /// A grid does not hold the stated number of robots.
    GridCount => "stm::range::grid",
    /// A grid puts several robots along an axis the corners share: they coincide.
    GridFlat => "stm::range::grid-flat",
    /// A robot's duration is not positive.
    DurationNotPositive => "stm::range::duration",
    /// A fraction of robots is outside 0 … 100 %.
    FractionOutOfRange => "stm::range::fraction",
    /// `at least` is not a whole number or a percentage.
    AtLeastNotWhole => "stm::range::at-least",
    /// `at least N` asks for more robots than the verify block starts.
    AtLeastTooMany => "stm::range::at-least-count",
    /// The robot is wider than the frame.
    RobotWiderThanFrame => "stm::robot::wider-than-frame",
    /// The robot is narrower than one pixel (warning).
    RobotBelowPixel => "stm::robot::below-pixel",

    // Placements
    /// A frame placement in a field that has regions.
    PlacementOutsideRegions => "stm::placement::outside-regions",
    /// `radius` on a whole-field behaviour, or `scale` on a lens.
    WrongSizeWord => "stm::placement::size-word",
    /// A placement has no `at`.
    NoCentre => "stm::placement::centre",
    /// A metric with a rim is placed as a whole-field behaviour.
    RimAsWholeField => "stm::placement::rim",
    /// A lens has no `radius`.
    NoRadius => "stm::placement::radius",

    // Regions, polygons and maps
    /// A polygon has fewer than 3 vertices.
    TooFewVertices => "stm::polygon::too-few",
    /// A region has no `boundary polygon`.
    NoBoundary => "stm::polygon::missing",
    /// Two vertices of a polygon coincide.
    RepeatedVertex => "stm::polygon::repeated-vertex",
    /// A vertex lies on the line between its neighbours.
    CollinearVertex => "stm::polygon::collinear",
    /// The boundary turns back on itself (a spike).
    DegenerateVertex => "stm::polygon::spike",
    /// The boundary crosses itself.
    SelfIntersecting => "stm::polygon::self-intersecting",
    /// A vertex is not finite.
    VertexNotFinite => "stm::polygon::not-finite",
    /// A vertex is too far out to compute with.
    VertexTooLarge => "stm::polygon::too-large",
    /// A strip map's ends are neighbours.
    BadStripEnds => "stm::polygon::strip-ends",
    /// A rectangle map's corners are not in boundary order.
    BadRectangleCorners => "stm::polygon::rectangle-corners",
    /// A strip or rectangle map names the wrong number of vertices.
    MapVertexCount => "stm::map::vertex-count",
    /// A map names a vertex the polygon does not have.
    NoSuchVertex => "stm::map::no-vertex",
    /// A map names a vertex twice.
    VertexNamedTwice => "stm::map::vertex-twice",
    /// An exit names a side the polygon does not have.
    NoSuchSide => "stm::map::no-side",
    /// A region's conformal map does not converge.
    MapNotConverged => "stm::map::not-converged",
    /// A region's conformal map fails.
    MapFailed => "stm::map::failed",
    /// A region's prevertices crowd: the map cannot be accurate.
    Crowding => "stm::crowding",

    // Verify blocks
    /// A verify block starts no robots.
    VerifyWithoutRobots => "stm::verify::robots",
    /// `arrive` without `of` and no single whole-field behaviour to arrive at.
    ArriveWithoutTarget => "stm::verify::target",
    /// Robots start within the arrival distance of their target: `arrive` holds at t = 0.
    ArrivedAtStart => "stm::verify::arrived-at-start",
    /// A `visit` whose every stop holds a robot's start: met at t = 0.
    VisitedAtStart => "stm::verify::visited-at-start",
    /// `no wall contact` in a field without regions: nothing to touch (warning).
    NoWalls => "stm::verify::no-walls",

    // Checks (after placing)
    /// A lens's rim does not meet the background.
    RimMismatch => "stm::adjacency::background",
    /// Two touching lenses differ in intensity where they meet.
    TouchMismatch => "stm::adjacency::touching",
    /// Two lenses overlap without `compose`.
    Overlap => "stm::overlap",
    /// A placement in a region lies outside its polygon.
    PlacedOutsideRegion => "stm::outside::placement",
    /// Robots start outside every region.
    RobotsOutside => "stm::outside::robots",
    /// An `arrive` target lies outside every region.
    TargetOutside => "stm::outside::target",
    /// Two regions overlap.
    RegionsOverlap => "stm::overlap::regions",
    /// Robots start outside the frame.
    StartOutsideFrame => "stm::outside-frame::start",
    /// An `arrive` target lies outside the frame.
    TargetOutsideFrame => "stm::outside-frame::target",
    /// A lens or region lies wholly outside the frame.
    OutsideFrame => "stm::outside-frame::placement",
    /// A lens lies partly outside the frame (warning).
    PartlyOutsideFrame => "stm::outside-frame::partly",
    /// A region's exit lies wholly outside the frame (warning).
    ExitOutsideFrame => "stm::outside-frame::exit",
    /// Robots start where the field shows no light (intensity zero, or index not positive).
    StartInDark => "stm::dark::start",
    /// No pixel of the frame shows light: the image is black.
    BlackImage => "stm::dark::image",

    // Warnings about the image
    /// The index is not positive over part of the frame.
    InvalidIndex => "stm::invalid-index",
    /// Part of the frame is brighter than white.
    Clipped => "stm::clipped",
    /// Part of the frame is darker than the projector floor.
    BelowFloor => "stm::below-floor",
    /// Part of the frame is dimmer than one 8-bit gray level.
    TooDark => "stm::too-dark",

    // Projector calibration (`response`, `flatfield`, `dither`)
    /// A response table or flat field named by the projector cannot be read.
    CalibrationFile => "stm::calibration::file",
    /// A response table's header, a row's shape, or a number in it is malformed.
    ResponseFormat => "stm::response::format",
    /// A response table's gray levels are out of range, repeated or missing.
    ResponseGrays => "stm::response::grays",
    /// A response table gives a negative (or non-finite) light.
    ResponseNegative => "stm::response::negative",
    /// A response table's light falls as gray rises, or never rises.
    ResponseNotMonotone => "stm::response::not-monotone",
    /// `response` given together with `gamma` or `floor`.
    ResponseWithPowerLaw => "stm::response::with-gamma",
    /// A flat field is not a PNG image.
    FlatfieldFormat => "stm::flatfield::format",
    /// A flat field is black, or has pixels where no light arrives.
    FlatfieldDark => "stm::flatfield::dark",
    /// `dither` names no dithering mode.
    UnknownDither => "stm::projector::dither",
    /// Part of a region asks more light than the flat field lets through (warning).
    FlatfieldClipped => "stm::flatfield::clipped",

    // Building and writing
    /// The robots of a field would cost too much time or memory to simulate.
    VerifyTooCostly => "stm::verify::cost",
    /// Two programs built into one folder define fields of the same name.
    OutputClash => "stm::output::clash",
    /// A robot's integration failed (step limit, or step size underflow).
    IntegrationFailed => "stm::verify::integration",

    // Robot populations (vary, noise, samples, confidence)
    /// A standard deviation in `vary` is negative.
    VaryNegative => "stm::population::negative-spread",
    /// A relative quantity (a `vary` spread, a confidence) is written without `%`.
    PercentWithoutSign => "stm::population::percent",
    /// A `noise` constant has the wrong unit.
    NoiseUnit => "stm::population::noise-unit",
    /// A `noise` constant is negative or not finite.
    NoiseNegative => "stm::population::noise-negative",
    /// `samples` is 0 or beyond the limit.
    SamplesOutOfRange => "stm::population::samples",
    /// A verify block varies its robots (`vary`, `noise`) but draws no `samples`.
    PopulationWithoutSamples => "stm::population::no-samples",
    /// A confidence is outside (0, 100) %.
    ConfidenceOutOfRange => "stm::population::confidence-range",
    /// `with confidence` on something other than `at least P %` over samples.
    ConfidenceWithoutFraction => "stm::population::confidence-fraction",
    /// `--partition K/N` is not 1 <= K <= N.
    BadPartition => "stm::population::partition",

    // Volumes (3D fields)
    /// A point with three coordinates in a 2D field.
    Point3dInField => "stm::volume::three-coordinates",
    /// A point with two coordinates in a volume.
    Point2dInVolume => "stm::volume::two-coordinates",
    /// A metric that reads `z` placed in a 2D field.
    MetricNeedsVolume => "stm::volume::metric-uses-z",
    /// Something only a volume has (`axis`, `elevation`, `leaves volume`) in a 2D field.
    VolumeOnly => "stm::volume::volume-only",
    /// Something a volume does not have (yet) in a volume.
    NotInVolume => "stm::volume::not-in-volume",
    /// A volume's two-count grid whose corners share no coordinate.
    GridPlane => "stm::volume::grid-plane",
    /// A volume with more voxels than the limit, or a side of less than one voxel.
    VolumeSize => "stm::volume::size",
    /// A voxel size that is not positive.
    VoxelNotPositive => "stm::volume::voxel",
    /// An elevation outside -90 … 90 degrees.
    ElevationOutOfRange => "stm::volume::elevation",
    /// An `axis` of zero length.
    AxisZero => "stm::volume::axis",

    // time: tlang
    /// `t` where a constant is needed (a robot's start, a duration, …).
    TimeNotAllowed => "stm::time::not-here",
    /// `t`, a phase, a fade or frames in a volume, or a metric reading `t` placed in one.
    TimeInVolume => "stm::time::volume",
    /// A phase's duration, a fade, a frame rate or a sequence length that is not positive.
    TimeNotPositive => "stm::time::not-positive",
    /// `frames N per U` with `U` not a time unit (`s`, `min`).
    FrameRateUnit => "stm::time::rate-unit",
    /// A phase without `for` that is not the last, or inside a cycle.
    PhaseWithoutDuration => "stm::time::open-phase",
    /// A region's phase with `for`: its timing is the field's phase's.
    RegionPhaseFor => "stm::time::region-phase-for",
    /// Two phases of the same name (or a region giving one phase twice).
    DuplicatePhase => "stm::time::duplicate-phase",
    /// A region's `phase NAME` names no phase of the field.
    UnknownPhase => "stm::time::unknown-phase",
    /// A `fade` before the first phase, after the last, next to another, or given twice.
    FadeMisplaced => "stm::time::fade-position",
    /// A `fade` longer than the phase it fades into or from.
    FadeTooLong => "stm::time::fade-too-long",
    /// Something after a `cycle`.
    CycleNotLast => "stm::time::cycle-not-last",
    /// A `cycle` without phases.
    EmptyCycle => "stm::time::empty-cycle",
    /// A field that varies continuously has no `frames N per s`.
    FramesNeeded => "stm::time::frames-needed",
    /// A sequence that varies until an end nothing sets.
    HorizonUnknown => "stm::time::horizon",
    /// More than 10 000 frames.
    TooManyFrames => "stm::time::too-many-frames",
    /// `frames` in a field where nothing varies (warning).
    FramesInStaticField => "stm::time::frames-static",
    /// `arrive` without `of` in a field whose rally moves.
    MovingTarget => "stm::time::moving-target",
    /// A `visit` or `no collision` distance, or an `arrive … by` time, that is not positive.
    ExpectNotPositive => "stm::time::expect-not-positive",
    /// A `let` or a metric parameter named `t`, the time.
    TimeReserved => "stm::time::reserved",
    /// `no collision` in a block of one robot: no pair to judge.
    CollisionAlone => "stm::time::collision-alone",
    /// Two robots of a `no collision` block start within its distance (warning).
    CollidedAtStart => "stm::time::collided-at-start",
    /// `arrive … by T` with `T` after every robot of the block has stopped (warning).
    DeadlineAfterRun => "stm::time::deadline-after-run",
    /// `frames … for T` ends the sequence before a phase starts.
    SequenceCut => "stm::time::sequence-cut",
}

impl Code {
    /// The parser's nesting limits: after one of these, it stops before recursing.
    pub fn is_too_deep(self) -> bool {
        matches!(
            self,
            Code::BracketsTooDeep | Code::TooManyMinus | Code::ExprTooDeep
        )
    }
}

impl fmt::Display for Code {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::Code;
    use std::collections::HashSet;

    #[test]
    fn codes_are_unique_and_well_formed() {
        let mut seen = HashSet::new();
        for c in Code::ALL {
            let s = c.as_str();
            assert!(seen.insert(s), "{s} is used by two codes");
            assert!(s.starts_with("stm::"), "{s}");
            assert!(
                s.chars()
                    .all(|ch| ch.is_ascii_lowercase() || ch == '-' || ch == ':'),
                "{s} is not kebab-case"
            );
        }
    }
}
