//! A region: a polygon mapped conformally from a simple virtual domain, with its
//! behaviours placed in that domain. The field shows
//! `I_phys(z) = I_virt(w(z)) |f'(w(z))|`, `w = f^{-1}(z)`, so robots' paths inside
//! are the virtual paths carried through the map, at the same times.

use num_complex::Complex64 as C;

use super::layer::Layer;
use crate::diagnostic::{Code, Diagnostic};
use crate::eval::{Dual, Scalar};
use crate::resolve::program::{MapKind, Metric, Placed, Region};
use crate::source::Span;
use sc::{ScError, ScMap};

/// Tolerance of the parameter problem.
pub const MAP_TOL: f64 = 1e-10;

#[derive(Clone, Debug)]
pub struct RegionModel {
    pub name: String,
    /// Shared by the snapshots of a field that varies in time: solved once.
    pub map: std::sync::Arc<ScMap>,
    /// Behaviours in virtual coordinates.
    pub layers: Vec<Layer>,
    pub background: f64,
    pub polygon: Vec<[f64; 2]>,
    /// Open sides: (name, side index from vertex i to i + 1).
    pub exits: Vec<(String, usize)>,
    pub span: Span,
}

impl RegionModel {
    /// Solve the region's map and place its behaviours in the virtual domain.
    /// `progress` hears from the parameter problem while the map is solved.
    pub fn new(
        region: &Region,
        metrics: &[Metric],
        background: f64,
        progress: &dyn Fn(sc::Progress),
    ) -> Result<RegionModel, Vec<Diagnostic>> {
        let verts: Vec<C> = region.polygon.iter().map(|p| C::new(p[0], p[1])).collect();
        let map = ScMap::with_progress(&verts, region.map, MAP_TOL, progress)
            .map_err(|e| vec![map_error(region, &verts, &e)])?;
        RegionModel::on_map(std::sync::Arc::new(map), region, metrics, background)
    }

    /// The region's behaviours (as `region` has them now, e.g. at one time of a
    /// field that varies) placed on a map already solved.
    pub fn with_placements(
        &self,
        region: &Region,
        metrics: &[Metric],
        background: f64,
    ) -> Result<RegionModel, Vec<Diagnostic>> {
        RegionModel::on_map(self.map.clone(), region, metrics, background)
    }

    fn on_map(
        map: std::sync::Arc<ScMap>,
        region: &Region,
        metrics: &[Metric],
        background: f64,
    ) -> Result<RegionModel, Vec<Diagnostic>> {
        let mut errors = Vec::new();
        let mut layers = Vec::new();
        for p in &region.placements {
            let mut placed: Placed = p.clone();
            if !p.centre_is_virtual {
                let z = C::new(p.centre[0], p.centre[1]);
                match map.inverse(z) {
                    Ok(w) => placed.centre = [w.re, w.im],
                    Err(_) => {
                        errors.push(
                            Diagnostic::error(Code::PlacedOutsideRegion, format!("`{}` is placed outside region `{}`", p.text, region.name))
                                .label(p.span, "its centre is not inside the polygon")
                                .secondary(region.span, "the region")
                                .help("behaviours of a region live inside it; give a point inside the boundary, or `virtual (u, v)`"),
                        );
                        continue;
                    }
                }
            }
            layers.push(Layer::new(&metrics[p.metric], &placed));
        }
        if !errors.is_empty() {
            return Err(errors);
        }
        Ok(RegionModel {
            name: region.name.clone(),
            map,
            layers,
            background,
            polygon: region.polygon.clone(),
            exits: region
                .exits
                .iter()
                .map(|x| (x.name.clone(), x.side))
                .collect(),
            span: region.span,
        })
    }

    pub fn contains(&self, p: [f64; 2]) -> bool {
        self.map.contains(C::new(p[0], p[1]))
    }

    /// Distance to the nearest wall (sides that are not exits), positive inside.
    pub fn clearance(&self, p: [f64; 2]) -> f64 {
        crate::geometry::wall_clearance(&self.polygon, |k| self.exits.iter().any(|e| e.1 == k), p)
    }

    /// `w(z)`: by Newton from `guess` when one is given and converges, else from scratch.
    /// Callers that follow a path carry their own last `w` (one per robot), so a
    /// result never depends on what another computation did before it.
    pub fn to_virtual(&self, p: [f64; 2], guess: Option<C>) -> Option<C> {
        let z = C::new(p[0], p[1]);
        guess
            .and_then(|g| self.map.inverse_near(z, g))
            .or_else(|| self.map.inverse(z).ok())
    }

    /// The virtual field at `w`, `background / (n₁ n₂ …)`.
    pub fn virtual_intensity<S: Scalar + Default>(&self, w: [S; 2]) -> S {
        S::constant(self.background) / super::layer::index_product(&self.layers, w)
    }

    /// Physical intensity at a point whose virtual image is `w`.
    pub fn intensity_at(&self, w: C) -> f64 {
        self.intensity_with(w, self.map.derivative(w))
    }

    /// [`RegionModel::intensity_at`] given `f'(w)` (as a grid inverse returns it).
    pub fn intensity_with(&self, w: C, fp: C) -> f64 {
        self.virtual_intensity([w.re, w.im]) * fp.norm()
    }

    /// Physical intensity and its gradient at `p` (inside), through `w(z)`.
    pub fn intensity_grad_at(&self, w: C) -> (f64, [f64; 2]) {
        let fp = self.map.derivative(w);
        // f'' by a central difference of the cheap product formula for f'.
        let h = 1e-6 * (1.0 + w.norm());
        let fpp = (self.map.derivative(w + h) - self.map.derivative(w - h)) / (2.0 * h);
        self.intensity_grad_with(w, fp, fpp)
    }

    /// `intensity_grad_at` given `f'(w)` and `f''(w)`.
    pub fn intensity_grad_with(&self, w: C, fp: C, fpp: C) -> (f64, [f64; 2]) {
        let iv = self.virtual_intensity([Dual::new(w.re, [1.0, 0.0]), Dual::new(w.im, [0.0, 1.0])]);
        let m = fp.norm();
        // dw/dz = 1/f' = a + ib: d/dx = a d/du + b d/dv, d/dy = -b d/du + a d/dv.
        let dwdz = 1.0 / fp;
        let (a, b) = (dwdz.re, dwdz.im);
        let (iu, ivv) = (iv.d[0], iv.d[1]);
        let grad_iv = [a * iu + b * ivv, -b * iu + a * ivv];
        // |f'(w(z))|: grad ln|f'| = (Re q, -Im q) with q = f'' / f'^2 (Cauchy–Riemann).
        let q = fpp / (fp * fp);
        let grad_m = [m * q.re, -m * q.im];
        (
            iv.v * m,
            [
                grad_iv[0] * m + iv.v * grad_m[0],
                grad_iv[1] * m + iv.v * grad_m[1],
            ],
        )
    }
}

/// What one robot carries through a region between two evaluations: its centre's
/// virtual point, `f'` there and an estimate of `f''`, from which the next centre
/// is predicted and the motors are placed (`RegionModel::motor_pair`).
#[derive(Clone, Copy, Debug)]
pub struct Local {
    z: C,
    w: C,
    fp: C,
    fpp: C,
}

/// Motors placed to second order (`w'' = -f''/f'^3`); `false` only to show that the
/// test of `motor_pair` fails with the first-order placement.
const SECOND_ORDER: bool = true;

impl RegionModel {
    /// Tolerance on `|f(w) - z|` of the inverse map (as the `sc` crate's).
    fn inverse_tol(&self) -> f64 {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in &self.polygon {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        1e-12 * (hi[0] - lo[0]).hypot(hi[1] - lo[1])
    }

    /// `f''(w)` by a central difference of `f'`.
    fn second_derivative(&self, w: C) -> C {
        let h = 1e-6 * (1.0 + w.norm());
        (self.map.derivative(w + h) - self.map.derivative(w - h)) / (2.0 * h)
    }

    /// `w(z)` and `f'(w)` for a robot's centre by Newton from the prediction of
    /// `last` (second order), to the map's inverse tolerance. A step whose
    /// quadratic-convergence error estimate `|f''| |r|^2 / (2 |f'|^2)` is below a
    /// tenth of it is taken without evaluating again (`f'` moved to first order).
    fn centre(&self, z: C, last: Option<Local>) -> Option<Local> {
        let tol = self.inverse_tol();
        if let Some(l) = last {
            let dz = z - l.z;
            let mut w = l.w + dz / l.fp - dz * dz * l.fpp / (2.0 * l.fp * l.fp * l.fp);
            let mut fpp = l.fpp;
            let mut prev: Option<(C, C)> = None;
            for _ in 0..8 {
                let (f, d) = self.map.forward_with_derivative(w);
                if !f.is_finite() || !d.is_finite() || d.norm() == 0.0 {
                    break;
                }
                if let Some((pw, pd)) = prev
                    && (w - pw).norm() > 0.0
                {
                    fpp = (d - pd) / (w - pw);
                }
                let r = z - f;
                if r.norm() <= tol {
                    return Some(Local { z, w, fp: d, fpp });
                }
                let step = r / d;
                if fpp.norm() * r.norm_sqr() / (2.0 * d.norm_sqr()) <= 0.1 * tol {
                    return Some(Local {
                        z,
                        w: w + step,
                        fp: d + fpp * step,
                        fpp,
                    });
                }
                prev = Some((w, d));
                w += step;
            }
        }
        let w = self.to_virtual([z.re, z.im], None)?;
        Some(Local {
            z,
            w,
            fp: self.map.derivative(w),
            fpp: self.second_derivative(w),
        })
    }

    /// Physical intensities at the two motors `c + o` and `c - o` of a robot whose
    /// centre and both motors are inside: the centre is mapped (`centre`), each
    /// motor placed from it by the local expansion `w(c + h) = w + h/f' - h^2 f''/(2 f'^3)`,
    /// then corrected by the one Newton step its single evaluation of `(f, f')` gives
    /// (`f'` moved to first order). The placement error is `O(|h|^3)`, so the
    /// correction leaves `O(|h|^6)`: relative to the exact map's intensities below
    /// 1e-7 on the maze (`tests/conformal.rs`). `state` is the robot's own.
    pub fn motor_pair(
        &self,
        c: [f64; 2],
        o: [f64; 2],
        state: &mut Option<Local>,
    ) -> Option<(f64, f64)> {
        let l = self.centre(C::new(c[0], c[1]), *state)?;
        let h = C::new(o[0], o[1]);
        let eta = h / l.fp;
        let bend = if SECOND_ORDER {
            -h * h * l.fpp / (2.0 * l.fp * l.fp * l.fp)
        } else {
            C::new(0.0, 0.0)
        };
        let z = C::new(c[0], c[1]);
        let eval = |sign: f64| {
            let wg = l.w + eta * sign + bend;
            let (f, d) = self.map.forward_with_derivative(wg);
            (wg, f, d)
        };
        let (p, m) = (eval(1.0), eval(-1.0));
        // f'' at the centre from the two motors (a secant, O(|eta|^2)): for the next call.
        let fpp = if (p.0 - m.0).norm() > 0.0 {
            (p.2 - m.2) / (p.0 - m.0)
        } else {
            l.fpp
        };
        let tol = self.inverse_tol();
        let intensity = |(mut wg, mut f, mut d): (C, C, C), sign: f64| {
            let zm = z + h * sign;
            for _ in 0..8 {
                let r = zm - f;
                let step = r / d;
                // The corrected point is off by about |f''| |r|^2 / (2 |f'|^2) (Newton's
                // quadratic error), the intensity by that over |f'/f''|: accept below
                // 1e-9, else evaluate again (near a corner, within a few δ).
                let e = fpp.norm() * r.norm_sqr() / (2.0 * d.norm_sqr());
                if r.norm() <= tol || e * fpp.norm() / d.norm() <= 1e-9 {
                    let w = wg + step;
                    return self.virtual_intensity([w.re, w.im]) * (d + fpp * step).norm();
                }
                wg += step;
                (f, d) = self.map.forward_with_derivative(wg);
            }
            f64::NAN
        };
        let i = [intensity(p, 1.0), intensity(m, -1.0)];
        if !(i[0].is_finite() && i[1].is_finite()) {
            return None;
        }
        *state = Some(Local { fpp, ..l });
        Some((i[0], i[1]))
    }
}

/// An SC failure as a diagnostic on the region.
fn map_error(region: &Region, verts: &[C], e: &ScError) -> Diagnostic {
    use sc::PolygonError as P;
    let vspan = |i: usize| region.vertex_spans.get(i).copied().unwrap_or(region.span);
    let map_span = region.map_span.unwrap_or(region.span);
    match e {
        ScError::Polygon(pe) => {
            let code = match pe {
                P::RepeatedVertex { .. } => Code::RepeatedVertex,
                P::CollinearAt { .. } => Code::CollinearVertex,
                P::Degenerate { .. } => Code::DegenerateVertex,
                P::SelfIntersection { .. } => Code::SelfIntersecting,
                P::NonFinite { .. } => Code::VertexNotFinite,
                P::TooLarge { .. } => Code::VertexTooLarge,
                P::TooFewVertices { .. } => Code::TooFewVertices,
                P::BadEnds { .. } => Code::BadStripEnds,
                P::BadCorners { .. } => Code::BadRectangleCorners,
            };
            let d = Diagnostic::error(code, format!("region `{}`: {pe}", region.name));
            match *pe {
                P::RepeatedVertex { i, j } => d.label(vspan(j), format!("vertex {j}")).secondary(vspan(i), format!("vertex {i}, the same point")).help("remove one of them"),
                P::CollinearAt { i } => d.label(vspan(i), "on the straight line between its neighbours").help("remove this vertex: it is not a corner"),
                P::Degenerate { i } => d.label(vspan(i), "the boundary turns back on itself here").help("a polygon's sides must not fold back"),
                P::SelfIntersection { edge_a, edge_b } => {
                    let n = region.polygon.len();
                    d.label(vspan(edge_a).to(vspan((edge_a + 1) % n)), format!("side {edge_a} (vertices {edge_a} to {})", (edge_a + 1) % n))
                        .secondary(vspan(edge_b).to(vspan((edge_b + 1) % n)), format!("crosses side {edge_b}"))
                        .help("the boundary must not cross itself; list the vertices in order around the region")
                }
                P::NonFinite { i } => d.label(vspan(i), "not finite"),
                P::TooLarge { i } => d.label(vspan(i), "too far out").help("regions are at most a frame across: check the unit of the polygon"),
                P::TooFewVertices { .. } => d.label(region.span, "too few vertices"),
                P::BadEnds { .. } => d.label(map_span, "here").help("a strip's two ends must not be neighbouring vertices: choose the vertices at the corridor's two ends"),
                P::BadCorners { .. } => d.label(map_span, "here").help("a rectangle's corners go in the order of the vertex list, each after the one before"),
            }
        }
        ScError::Crowding {
            min_spacing,
            derivative_span,
            suggestion,
        } => {
            let help = crowding_help(region, verts, *suggestion);
            Diagnostic::error(Code::Crowding, format!("region `{}` cannot be mapped accurately to a {}", region.name, region.map.name()))
                .label(map_span, format!("prevertices crowd to {min_spacing:.1e} apart and |f'| spans {derivative_span:.1e}"))
                .help(help)
        }
        ScError::NotConverged {
            residual,
            iterations,
        } => not_converged(
            region,
            map_span,
            format!("residual {residual:.1e} after {iterations} iterations"),
        ),
        ScError::TimeLimit {
            seconds,
            residual,
            iterations,
        } => not_converged(
            region,
            map_span,
            format!("residual {residual:.1e} after {iterations} iterations ({seconds:.0} s)"),
        ),
        ScError::Outside => Diagnostic::error(
            Code::MapFailed,
            format!("the map of region `{}` failed", region.name),
        )
        .label(region.span, "here"),
    }
}

/// A parameter problem that stopped short (by its iteration cap or its time limit).
fn not_converged(region: &Region, map_span: Span, label: String) -> Diagnostic {
    Diagnostic::error(
        Code::MapNotConverged,
        format!("the map of region `{}` did not converge", region.name),
    )
    .label(map_span, label)
    .help("simplify the polygon, or choose other ends or corners")
}

/// Advice for a map whose prevertices crowd: only what was checked to work. A side
/// far shorter than the others is the likely cause (a vertex a hair away from where
/// it was meant to be); else the map the `sc` crate suggests, if solving it
/// succeeds; else a hint without vertex numbers.
fn crowding_help(region: &Region, verts: &[C], suggestion: Option<MapKind>) -> String {
    let n = verts.len();
    let sides: Vec<f64> = (0..n)
        .map(|i| (verts[(i + 1) % n] - verts[i]).norm())
        .collect();
    let longest = sides.iter().copied().fold(0.0, f64::max);
    if let Some((k, &short)) = sides.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1))
        && short < 1e-6 * longest
    {
        return format!(
            "side {k} (vertices {k} to {}) is only {} um long, against {} um for the longest: remove one of its vertices or put it where it was meant to be",
            (k + 1) % n,
            crate::units::show(short),
            crate::units::show(longest)
        );
    }
    let works = |kind: MapKind| kind != region.map && ScMap::new(verts, kind, MAP_TOL).is_ok();
    match suggestion {
        Some(kind @ MapKind::Strip { ends }) if works(kind) => format!(
            "`map to strip ends {}, {}` maps it accurately (checked): strips suit long corridors",
            ends.0, ends.1
        ),
        Some(kind @ MapKind::Rectangle { corners }) if works(kind) => format!(
            "`map to rectangle corners {}, {}, {}, {}` maps it accurately (checked)",
            corners[0], corners[1], corners[2], corners[3]
        ),
        _ => match region.map {
            MapKind::Disk => "a long corridor maps better to a strip (`map to strip ends I, J`, with I and J vertices at its two ends) or a rectangle (`map to rectangle corners I, J, K, L`)".to_string(),
            _ => "choose other vertices as the ends or corners: ones at the far ends of the region, so that its long sides run between them".to_string(),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::FileId;

    fn square() -> (Region, Vec<C>) {
        let span = Span {
            file: FileId(0),
            lo: 0,
            hi: 0,
        };
        let polygon = vec![[0.0, 0.0], [4.0, 0.0], [4.0, 1.0], [0.0, 1.0]];
        let verts = polygon.iter().map(|p| C::new(p[0], p[1])).collect();
        let region = Region {
            name: "r".into(),
            vertex_spans: vec![span; 4],
            polygon,
            map: MapKind::Disk,
            map_span: None,
            exits: Vec::new(),
            placements: Vec::new(),
            span,
        };
        (region, verts)
    }

    /// A suggested map is named only when it was solved: strip ends that fail (here
    /// neighbours) give a hint without vertex numbers.
    #[test]
    fn crowding_advice_names_only_maps_that_work() {
        let (region, verts) = square();
        let bad = crowding_help(&region, &verts, Some(MapKind::Strip { ends: (0, 1) }));
        assert!(!bad.contains("ends 0, 1"), "{bad}");
        assert!(bad.contains("strip ends I, J"), "{bad}");
        let good = crowding_help(&region, &verts, Some(MapKind::Strip { ends: (0, 2) }));
        assert!(
            good.contains("`map to strip ends 0, 2` maps it accurately"),
            "{good}"
        );
    }
}
