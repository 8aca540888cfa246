//! The public map type: solves the parameter problem of the chosen domain
//! (disk, strip, rectangle), assembles the forward map, checks it and
//! answers forward and inverse queries in user coordinates.

use num_complex::Complex64 as C;
use rayon::prelude::*;
use std::time::Instant;

use super::disk::solve_disk;
use super::error::{PolygonError, ScError};
use super::forward::Forward;
use super::integrand::{Node, Shape};
use super::inverse::{self, Grid, Inverse};
use super::kind::MapKind;
use super::options::{Options, Progress};
use super::polygon::{Polygon, validate_polygon};
use super::rectangle::{check_corners, internal_corners, solve_rect};
use super::solve::Watch;
use super::strip::{Layout, side_nodes, solve_strip};

/// How well the map reproduces the polygon.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Accuracy {
    /// Max over sides of |integrated length - true length| / true length.
    pub side_residual: f64,
    /// Max distance of mapped virtual-boundary points from the polygon's
    /// boundary, relative to the polygon's diameter.
    pub boundary_error: f64,
    /// Wall-clock time of the parameter problem (with the polygon checks).
    pub solve_seconds: f64,
    /// Wall-clock time after it: the fast evaluator, the inverse's anchors
    /// and this accuracy check.
    pub setup_seconds: f64,
    pub iterations: usize,
    /// Smallest prevertex spacing (relative to 2 pi for the disk).
    pub min_spacing: f64,
    /// max |f'| / min |f'| over mid-gap boundary points.
    pub derivative_span: f64,
}

impl Accuracy {
    /// After the solve, before the accuracy check fills in the measurements.
    fn pending(iterations: usize) -> Accuracy {
        Accuracy {
            side_residual: 0.0,
            boundary_error: 0.0,
            solve_seconds: 0.0,
            setup_seconds: 0.0,
            iterations,
            min_spacing: 0.0,
            derivative_span: 0.0,
        }
    }
}

#[derive(Debug, Clone)]
pub struct ScMap {
    kind: MapKind,
    polygon: Polygon,
    /// Integrand, constant, prevertex images and fast evaluator (internal w).
    fwd: Forward,
    strip_layout: Option<(usize, usize)>,
    accuracy: Accuracy,
    tol: f64,
    /// Known interior points (w, z) used to start the inverse map.
    anchors: inverse::Anchors,
    /// Rectangle maps with L < 1 work in a rotated rectangle: internal
    /// w = a w_user + b.
    to_int: Option<(C, C)>,
    /// Prevertices in user coordinates.
    pv_user: Vec<C>,
}

impl ScMap {
    /// Solve the parameter problem to `tol`.
    pub fn new(vertices: &[C], kind: MapKind, tol: f64) -> Result<ScMap, ScError> {
        ScMap::with_options(vertices, kind, tol, &Options::default())
    }

    /// `new`, calling `progress` with each `Progress` report (for a spinner
    /// on long parameter problems).
    pub fn with_progress(
        vertices: &[C],
        kind: MapKind,
        tol: f64,
        progress: &dyn Fn(Progress),
    ) -> Result<ScMap, ScError> {
        let options = Options {
            progress: Some(progress),
            ..Options::default()
        };
        ScMap::with_options(vertices, kind, tol, &options)
    }

    /// `new` with progress reports and an optional time limit (see `Options`).
    pub fn with_options(
        vertices: &[C],
        kind: MapKind,
        tol: f64,
        options: &Options,
    ) -> Result<ScMap, ScError> {
        // Without a progress callback (which must be called from this
        // thread), the whole constructor runs as one job of rayon's pool:
        // its parallel parts then start from a worker, which does the work
        // itself while the other threads are busy, instead of this thread
        // handing each part over and waiting for a worker to be scheduled
        // (on a loaded machine that wait dominated). Same bits either way.
        if options.progress.is_none() && rayon::current_thread_index().is_none() {
            let time_limit = options.time_limit;
            return rayon::scope(|_| {
                let options = Options {
                    progress: None,
                    time_limit,
                };
                ScMap::construct(vertices, kind, tol, &options)
            });
        }
        ScMap::construct(vertices, kind, tol, options)
    }

    fn construct(
        vertices: &[C],
        kind: MapKind,
        tol: f64,
        options: &Options,
    ) -> Result<ScMap, ScError> {
        let start = Instant::now();
        let mut watch = Watch::new(*options);
        let poly = validate_polygon(vertices)?;
        let n = poly.len();
        let tol = tol.clamp(1e-14, 1e-3);
        let mut side_logs = None;
        let mut map = match kind {
            MapKind::Disk => {
                let d = solve_disk(&poly, tol, &mut watch).map_err(|e| match e {
                    ScError::Crowding {
                        min_spacing,
                        derivative_span,
                        ..
                    } => ScError::Crowding {
                        min_spacing,
                        derivative_span,
                        suggestion: suggest(&poly, kind),
                    },
                    e => e,
                })?;
                let z_pv = poly.vertices.clone();
                ScMap {
                    kind,
                    polygon: poly.clone(),
                    fwd: Forward::new(d.integrand, d.logc, z_pv, [C::new(0.0, 0.0); 2]),
                    strip_layout: None,
                    accuracy: Accuracy::pending(d.report.iterations),
                    tol,
                    anchors: Default::default(),
                    to_int: None,
                    pv_user: Vec::new(),
                }
            }
            MapKind::Strip { ends } => {
                if ends.0 >= n || ends.1 >= n {
                    return Err(PolygonError::BadEnds {
                        ends,
                        reason: "index out of range",
                    }
                    .into());
                }
                if ends.0 == ends.1 {
                    return Err(PolygonError::BadEnds {
                        ends,
                        reason: "the two ends are the same vertex",
                    }
                    .into());
                }
                if (ends.0 + 1) % n == ends.1 || (ends.1 + 1) % n == ends.0 {
                    return Err(PolygonError::BadEnds {
                        ends,
                        reason: "the ends are adjacent; each side of the strip needs a vertex",
                    }
                    .into());
                }
                let (em, ep) = (poly.internal_index(ends.0), poly.internal_index(ends.1));
                let mut s = solve_strip(&poly, em, ep, tol, &mut watch)?;
                side_logs = s.side_logs.take();
                let z_pv = s.pv_vertex.iter().map(|&v| poly.vertices[v]).collect();
                let z_ends = [poly.vertices[em], poly.vertices[ep]];
                ScMap {
                    kind,
                    polygon: poly.clone(),
                    fwd: Forward::new(s.integrand, s.logc, z_pv, z_ends),
                    strip_layout: Some((em, ep)),
                    accuracy: Accuracy::pending(s.report.iterations),
                    tol,
                    anchors: Default::default(),
                    to_int: None,
                    pv_user: Vec::new(),
                }
            }
            MapKind::Rectangle { corners } => {
                check_corners(&poly, corners)?;
                let ic = internal_corners(&poly, corners);
                let r = solve_rect(&poly, ic, tol, &mut watch)?;
                let z_pv = poly.vertices.clone();
                ScMap {
                    kind,
                    polygon: poly.clone(),
                    fwd: Forward::new(r.integrand, r.logc, z_pv, [C::new(0.0, 0.0); 2]),
                    strip_layout: None,
                    accuracy: Accuracy::pending(r.report.iterations),
                    tol,
                    anchors: Default::default(),
                    to_int: r.to_int,
                    pv_user: Vec::new(),
                }
            }
        };
        map.pv_user = map.fwd.ig.w.iter().map(|&w| map.uw(w)).collect();
        map.accuracy.solve_seconds = start.elapsed().as_secs_f64();
        map.check_crowding()?;
        // The accuracy check's side integrals need only the integrand:
        // without a progress callback (whose reports must come from this
        // thread) they run beside the evaluator's build, filling the
        // threads it leaves idle (its tree walk is serial). Same bits.
        let ints = if options.progress.is_none() {
            let (e, ints) = rayon::join(
                || map.fwd.evaluator(&Options::default()),
                || map.side_integrals(side_logs.as_deref()),
            );
            map.fwd.set_evaluator(e);
            ints
        } else {
            map.fwd.build_evaluator(options);
            options.report(Progress::Check);
            map.side_integrals(side_logs.as_deref())
        };
        // The anchors and the accuracy figures both only read the map.
        let (anchors, accuracy) =
            rayon::join(|| inverse::anchors(&map.fwd), || map.measured(&ints));
        map.anchors = anchors;
        map.accuracy = accuracy;
        map.accuracy.setup_seconds = start.elapsed().as_secs_f64() - map.accuracy.solve_seconds;
        if map.accuracy.side_residual > 10.0 * tol.max(1e-12)
            || map.accuracy.boundary_error > 10.0 * tol.max(1e-12)
        {
            return Err(ScError::NotConverged {
                residual: map.accuracy.side_residual.max(map.accuracy.boundary_error),
                iterations: map.accuracy.iterations,
            });
        }
        Ok(map)
    }

    /// Rectangle maps: the virtual rectangle's length L (corners 0, L, L+i, i).
    pub fn rectangle_length(&self) -> Option<f64> {
        match self.fwd.ig.shape {
            Shape::Rect { len } if self.to_int.is_some() => Some(1.0 / len),
            Shape::Rect { len } => Some(len),
            _ => None,
        }
    }

    pub fn kind(&self) -> MapKind {
        self.kind
    }

    /// The forward map (internal w), for the crate's unit tests.
    #[cfg(test)]
    pub(crate) fn forward_map(&self) -> &Forward {
        &self.fwd
    }

    pub fn polygon(&self) -> &Polygon {
        &self.polygon
    }

    /// Prevertices in the internal (CCW) order; see `prevertex_of`.
    pub fn prevertices(&self) -> &[C] {
        &self.pv_user
    }

    /// Prevertex of user vertex u (None for a strip end, which is at infinity).
    pub fn prevertex_of(&self, u: usize) -> Option<C> {
        let k = self.polygon.internal_index(u);
        self.fwd
            .z_pv
            .iter()
            .position(|z| *z == self.polygon.vertices[k])
            .map(|i| self.pv_user[i])
    }

    pub fn accuracy(&self) -> Accuracy {
        self.accuracy
    }

    /// Point in the (closed) polygon.
    pub fn contains(&self, z: C) -> bool {
        self.polygon.contains(z)
    }

    /// User virtual coordinate -> internal (rotated rectangles only). A
    /// user prevertex maps to the stored internal one exactly: one rounding
    /// there would move f by ~sqrt(1e-16) at a convex corner.
    #[inline]
    fn iw(&self, w: C) -> C {
        match self.to_int {
            Some((a, b)) => match self.pv_user.iter().position(|&p| p == w) {
                Some(k) => self.fwd.ig.w[k],
                None => a * w + b,
            },
            None => w,
        }
    }

    /// Internal virtual coordinate -> user.
    #[inline]
    fn uw(&self, w: C) -> C {
        match self.to_int {
            Some((a, b)) => (w - b) / a,
            None => w,
        }
    }

    /// Point in the closed virtual domain.
    pub fn virtual_contains(&self, w: C) -> bool {
        let w = self.iw(w);
        match self.fwd.ig.shape {
            Shape::Disk => w.norm() <= 1.0 + 1e-14,
            Shape::Strip { .. } => w.im >= -1e-14 && w.im <= 1.0 + 1e-14,
            Shape::Rect { len } => {
                w.im >= -1e-14 && w.im <= 1.0 + 1e-14 && w.re >= -1e-14 && w.re <= len + 1e-14
            }
        }
    }

    /// Forward map by quadrature from the nearest prevertex (reference path).
    pub fn forward_quadrature(&self, w: C) -> C {
        self.fwd.quadrature(self.iw(w))
    }

    /// Virtual -> physical.
    pub fn forward(&self, w: C) -> C {
        self.fwd.eval(self.iw(w))
    }

    /// f'(w).
    pub fn derivative(&self, w: C) -> C {
        match self.to_int {
            Some((a, _)) => self.fwd.der(self.iw(w)) * a,
            None => self.fwd.der(w),
        }
    }

    /// f, f' and f'' together (f'' from the evaluator's series where they cover `w`).
    pub fn forward_with_derivatives(&self, w: C) -> (C, C, C) {
        match self.to_int {
            Some((a, _)) => {
                let (z, d, dd) = self.fwd.eval_der2(self.iw(w));
                (z, d * a, dd * a * a)
            }
            None => self.fwd.eval_der2(w),
        }
    }

    /// f and f' together.
    pub fn forward_with_derivative(&self, w: C) -> (C, C) {
        match self.to_int {
            Some((a, _)) => {
                let (z, d) = self.fwd.eval_der(self.iw(w));
                (z, d * a)
            }
            None => self.fwd.eval_der(w),
        }
    }

    /// Side integrals C * I_k for every internal side k (one task per side,
    /// so the bits do not depend on the threads). Strip maps may pass the
    /// solver's log F' at each side's nodes (`StripData::side_logs`): the
    /// same terms, without evaluating F' again.
    fn side_integrals(&self, side_logs: Option<&[Vec<C>]>) -> Vec<C> {
        let n = self.polygon.len();
        let ig = &self.fwd.ig;
        let logc = self.fwd.logc;
        match self.strip_layout {
            None => (0..n)
                .into_par_iter()
                .map_init(Vec::new, |nodes: &mut Vec<Node>, k| {
                    nodes.clear();
                    ig.nodes_between(k, (k + 1) % n, nodes);
                    ig.sum(nodes, logc)
                })
                .collect(),
            Some((em, ep)) => {
                let lay = Layout::new(n, em, ep);
                let ints: Vec<C> = (0..n)
                    .into_par_iter()
                    .map_init(Vec::new, |nodes, i| {
                        side_nodes(ig, &lay, i, nodes);
                        match side_logs.map(|l| &l[i]) {
                            Some(logs) if logs.len() == nodes.len() && !logs.is_empty() => {
                                ig.sum_logs(nodes, logs, logc)
                            }
                            _ => ig.sum(nodes, logc),
                        }
                    })
                    .collect();
                let mut out = vec![C::new(0.0, 0.0); n];
                for (i, v) in ints.into_iter().enumerate() {
                    out[lay.ord[i]] = v;
                }
                out
            }
        }
    }

    /// Points on the virtual boundary, between consecutive prevertices.
    fn boundary_samples(&self, per_gap: usize) -> Vec<C> {
        let mut pts = Vec::new();
        match self.fwd.ig.shape {
            Shape::Disk => {
                let n = self.fwd.ig.n();
                let mut th: Vec<f64> = self.fwd.ig.w.iter().map(|w| w.im.atan2(w.re)).collect();
                for t in th.iter_mut() {
                    if *t < 0.0 {
                        *t += std::f64::consts::TAU;
                    }
                }
                for k in 0..n {
                    let a = th[k];
                    let mut b = if k + 1 < n {
                        th[k + 1]
                    } else {
                        std::f64::consts::TAU
                    };
                    if b < a {
                        b += std::f64::consts::TAU;
                    }
                    for i in 1..per_gap {
                        let s = i as f64 / per_gap as f64;
                        pts.push(C::from_polar(1.0, a + s * (b - a)));
                    }
                }
            }
            Shape::Rect { .. } => {
                let n = self.fwd.ig.n();
                for k in 0..n {
                    let (a, b) = (self.fwd.ig.w[k], self.fwd.ig.w[(k + 1) % n]);
                    for i in 1..per_gap {
                        pts.push(a + (b - a) * (i as f64 / per_gap as f64));
                    }
                }
            }
            Shape::Strip { .. } => {
                for im in [0.0, 1.0] {
                    let mut xs: Vec<f64> = self
                        .fwd
                        .ig
                        .w
                        .iter()
                        .filter(|w| w.im == im)
                        .map(|w| w.re)
                        .collect();
                    xs.sort_by(f64::total_cmp);
                    xs.insert(0, self.fwd.ig.left - 1.0);
                    xs.push(self.fwd.ig.right + 1.0);
                    for p in xs.windows(2) {
                        for i in 1..per_gap {
                            let s = i as f64 / per_gap as f64;
                            pts.push(C::new(p[0] + s * (p[1] - p[0]), im));
                        }
                    }
                }
            }
        }
        pts
    }

    fn check_crowding(&self) -> Result<(), ScError> {
        let n = self.fwd.ig.n();
        let mut min_sp = f64::INFINITY;
        for i in 0..n {
            for j in 0..n {
                let same_side = !matches!(self.fwd.ig.shape, Shape::Strip { .. })
                    || self.fwd.ig.w[i].im == self.fwd.ig.w[j].im;
                if i != j && same_side {
                    min_sp = min_sp.min(self.fwd.ig.d(i, j).norm());
                }
            }
        }
        let samples = self.boundary_samples(2);
        let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
        for w in samples {
            let d = self.fwd.ig.fprime(w, self.fwd.logc).norm();
            lo = lo.min(d);
            hi = hi.max(d);
        }
        let span = hi / lo;
        let crowded = match self.fwd.ig.shape {
            Shape::Disk => min_sp < 1e-14 * std::f64::consts::TAU || span > 1e12,
            Shape::Strip { .. } | Shape::Rect { .. } => span > 1e12,
        };
        if crowded || !span.is_finite() {
            return Err(ScError::Crowding {
                min_spacing: min_sp,
                derivative_span: span,
                suggestion: suggest(&self.polygon, self.kind),
            });
        }
        Ok(())
    }

    /// The accuracy figures, given the side integrals `side_integrals`
    /// (reads only the evaluator, so it may run beside the anchors).
    fn measured(&self, ints: &[C]) -> Accuracy {
        let mut side = 0.0f64;
        for (k, i) in ints.iter().enumerate() {
            let l = self.polygon.side_length(k);
            side = side.max((i.norm() - l).abs() / l);
        }
        let mut be = 0.0f64;
        for w in self.boundary_samples(8) {
            let z = self.fwd.eval(w);
            be = be.max(self.polygon.boundary_distance(z));
        }
        let n = self.fwd.ig.n();
        let mut min_sp = f64::INFINITY;
        for i in 0..n {
            for j in 0..i {
                if !matches!(self.fwd.ig.shape, Shape::Strip { .. })
                    || self.fwd.ig.w[i].im == self.fwd.ig.w[j].im
                {
                    min_sp = min_sp.min(self.fwd.ig.d(i, j).norm());
                }
            }
        }
        let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
        for w in self.boundary_samples(2) {
            let d = self.fwd.der(w).norm();
            lo = lo.min(d);
            hi = hi.max(d);
        }
        Accuracy {
            side_residual: side,
            boundary_error: be / self.polygon.diameter,
            min_spacing: match self.fwd.ig.shape {
                Shape::Disk => min_sp / std::f64::consts::TAU,
                Shape::Strip { .. } | Shape::Rect { .. } => min_sp,
            },
            derivative_span: hi / lo,
            ..self.accuracy
        }
    }

    /// The inverse map's view of this map (internal coordinates).
    fn inverter(&self) -> Inverse<'_> {
        Inverse {
            fwd: &self.fwd,
            polygon: &self.polygon,
            anchors: &self.anchors,
            tol: self.tol,
        }
    }

    /// Newton from a guess; None if it does not converge.
    pub fn inverse_near(&self, z: C, w_guess: C) -> Option<C> {
        self.inverter()
            .near(z, self.iw(w_guess))
            .map(|w| self.uw(w))
    }

    /// Inverse of a lone point: integrate dw/ds = (z - z_a)/f'(w) from a
    /// known point whose straight path to z stays inside, then Newton.
    pub fn inverse(&self, z: C) -> Result<C, ScError> {
        self.inverter().lone(z).map(|w| self.uw(w))
    }

    /// Inverse over a pixel grid (row-major), None outside the polygon.
    /// Same as `inverse_grid_rows(grid, 0..grid.height)`.
    pub fn inverse_grid(&self, grid: &Grid) -> Vec<Option<C>> {
        self.inverse_grid_rows(grid, 0..grid.height)
    }

    /// Inverse over the band of rows `rows` of a pixel grid (row-major,
    /// `rows.len() * grid.width` entries). Bands are independent of each
    /// other (no shared state, `ScMap` is `Sync`), so callers may compute
    /// them on separate threads and concatenate. Within a band each pixel
    /// starts Newton from its left neighbour, else the pixel above (in the
    /// band), else the lone-point inverse.
    pub fn inverse_grid_rows(&self, grid: &Grid, rows: std::ops::Range<usize>) -> Vec<Option<C>> {
        let mut out = self.inverter().grid_rows(grid, rows);
        if self.to_int.is_some() {
            for v in out.iter_mut().flatten() {
                *v = self.uw(*v);
            }
        }
        out
    }

    /// [`ScMap::inverse_grid_rows`] with `f'(w)` at each pixel's `w`: the same
    /// bits as [`ScMap::derivative`] there, mostly without evaluating it again
    /// (Newton's last evaluation at each pixel had it).
    pub fn inverse_grid_rows_with_derivative(
        &self,
        grid: &Grid,
        rows: std::ops::Range<usize>,
    ) -> Vec<Option<(C, C)>> {
        let (j0, j1) = (rows.start, rows.end.min(grid.height));
        let mut out = vec![None; grid.width * j1.saturating_sub(j0)];
        self.inverse_grid_rows_into(grid, j0, &mut out);
        out
    }

    /// [`ScMap::inverse_grid_rows_with_derivative`] written into `out`: the
    /// whole rows from `j0` that it holds (`None` where outside; `out` may start
    /// with anything), so that callers fill one frame-sized buffer band by band.
    pub fn inverse_grid_rows_into(&self, grid: &Grid, j0: usize, out: &mut [Option<(C, C)>]) {
        self.inverter().grid_rows_into(grid, j0, out);
        if self.to_int.is_some() {
            // Internal f' is to a rescaled w: ask `derivative` itself at the user w.
            for v in out.iter_mut().flatten() {
                let w = self.uw(v.0);
                *v = (w, self.derivative(w));
            }
        }
    }
}

/// What to suggest when a map of `kind` crowds: always another kind. For
/// the disk, a strip between the two vertices farthest apart (not
/// adjacent); for a rectangle, the strip between its corners 0 and 2
/// (through which the rectangle was solved, so that strip map exists); for
/// a strip, nothing (a disk crowds worse, and a rectangle is solved through
/// the same kind of strip map).
fn suggest(poly: &Polygon, kind: MapKind) -> Option<MapKind> {
    match kind {
        MapKind::Disk => farthest_strip(poly),
        MapKind::Rectangle { corners } => Some(MapKind::Strip {
            ends: (corners[0], corners[2]),
        }),
        MapKind::Strip { .. } => None,
    }
}

/// A strip between the two vertices farthest apart (non-adjacent; None for
/// a triangle).
fn farthest_strip(poly: &Polygon) -> Option<MapKind> {
    let n = poly.len();
    if n < 4 {
        return None;
    }
    let mut best = (0, 2, 0.0);
    for i in 0..n {
        for j in i + 2..n {
            if i == 0 && j == n - 1 {
                continue;
            }
            let d = (poly.vertices[i] - poly.vertices[j]).norm();
            if d > best.2 {
                best = (i, j, d);
            }
        }
    }
    Some(MapKind::Strip {
        ends: (poly.user_index(best.0), poly.user_index(best.1)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crowding_suggests_another_kind() {
        let l = [
            (0.0, 0.0),
            (2.0, 0.0),
            (2.0, 1.0),
            (1.0, 1.0),
            (1.0, 2.0),
            (0.0, 2.0),
        ]
        .map(|(x, y)| C::new(x, y));
        let poly = validate_polygon(&l).unwrap();
        assert!(matches!(
            suggest(&poly, MapKind::Disk),
            Some(MapKind::Strip { .. })
        ));
        assert_eq!(suggest(&poly, MapKind::Strip { ends: (0, 3) }), None);
        assert_eq!(
            suggest(
                &poly,
                MapKind::Rectangle {
                    corners: [0, 1, 3, 5]
                }
            ),
            Some(MapKind::Strip { ends: (0, 3) })
        );
        let tri = validate_polygon(&l[..3]).unwrap();
        assert_eq!(suggest(&tri, MapKind::Disk), None);
    }
}
