//! Quantities read off a trajectory: closest approach, return distance, period.

use super::simulate::{Pose, Trajectory};

/// Points of the path, from the dense output when there is one (finer than steps).
pub fn samples(t: &Trajectory, per_step: usize) -> Vec<Pose> {
    match &t.solution {
        Some(_) if t.path.len() > 1 => {
            let mut out = Vec::with_capacity(t.path.len() * per_step);
            for w in t.path.windows(2) {
                for k in 0..per_step {
                    let s = w[0].t + (w[1].t - w[0].t) * k as f64 / per_step as f64;
                    out.extend(t.sample(s));
                }
            }
            out.extend(t.sample(t.t_end));
            out
        }
        _ => t
            .path
            .iter()
            .map(|p| Pose {
                x: p.x,
                y: p.y,
                heading: p.heading,
            })
            .collect(),
    }
}

/// Closest distance of the path to a point.
pub fn closest(t: &Trajectory, p: [f64; 2]) -> f64 {
    let d = |q: &Pose| (q.x - p[0]).hypot(q.y - p[1]);
    samples(t, 8).iter().map(d).fold(d(&t.end), f64::min)
}

/// Closest return to the start after first going farther than `away` from it.
pub fn return_distance(t: &Trajectory, start: Pose, away: f64) -> Option<f64> {
    let pts = samples(t, 32);
    let d = |q: &Pose| (q.x - start.x).hypot(q.y - start.y);
    let left = pts.iter().position(|q| d(q) > away)?;
    pts[left..].iter().map(d).reduce(f64::min)
}

/// Mean time between upward crossings of the heading through its mean: the period
/// of an oscillating path. `None` with fewer than two crossings.
pub fn period(t: &Trajectory) -> Option<f64> {
    let n = 4000;
    let times: Vec<f64> = (0..=n).map(|k| t.t_end * k as f64 / n as f64).collect();
    let headings: Vec<f64> = match &t.solution {
        Some(_) => times
            .iter()
            .filter_map(|&s| t.sample(s))
            .map(|p| p.heading)
            .collect(),
        None => return None,
    };
    let mean = headings.iter().sum::<f64>() / headings.len() as f64;
    let mut ups = Vec::new();
    for k in 1..headings.len() {
        let (a, b) = (headings[k - 1] - mean, headings[k] - mean);
        if a < 0.0 && b >= 0.0 {
            ups.push(times[k - 1] + (times[k] - times[k - 1]) * (-a) / (b - a));
        }
    }
    (ups.len() >= 2).then(|| (ups[ups.len() - 1] - ups[0]) / (ups.len() - 1) as f64)
}

/// Time of the closest return to the start after first going farther than `away`.
pub fn return_time(t: &Trajectory, start: Pose, away: f64) -> Option<f64> {
    t.solution.as_ref()?;
    let n = 20_000;
    let d = |s: f64| {
        t.sample(s)
            .map_or(f64::INFINITY, |q| (q.x - start.x).hypot(q.y - start.y))
    };
    let times: Vec<f64> = (0..=n).map(|k| t.t_end * k as f64 / n as f64).collect();
    let left = times.iter().position(|&s| d(s) > away)?;
    let (mut best, mut best_d) = (times[left], f64::INFINITY);
    for &s in &times[left..] {
        let ds = d(s);
        if ds < best_d {
            best = s;
            best_d = ds;
        }
    }
    // Refine by golden-section search on the dense output around the best sample.
    let h = t.t_end / n as f64;
    let (mut a, mut b) = ((best - h).max(0.0), (best + h).min(t.t_end));
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..60 {
        let (c, e) = (b - g * (b - a), a + g * (b - a));
        if d(c) < d(e) {
            b = e;
        } else {
            a = c;
        }
    }
    Some(0.5 * (a + b))
}
