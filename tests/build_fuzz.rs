//! Build fuzzer: a grammar-aware generator of valid `.stm` programs, each resolved and
//! every field built with `stmc::build::build_field`, twice.
//!
//! For every generated program it asserts:
//! - no panic anywhere in resolve or build (caught per case; the program is printed,
//!   with a line-by-line minimised reproducer);
//! - no hang: a watchdog ends the run, printing the program, if one case takes longer
//!   than `STMC_FUZZ_HANG_S` seconds (default 120); sizes and simulated times are small,
//!   so a case normally takes milliseconds;
//! - determinism: two builds of a field give the same `Built::encode` bytes (all five
//!   outputs), or the same diagnostics;
//! - diagnostics' spans lie inside their files;
//! - for every `STMC_FUZZ_WRITE_EVERY`-th case (default 16), `Built::write` to a temporary
//!   folder leaves exactly the five files of each built field and no temporary file.
//!
//! A second test runs the `stmc test -o DIR` binary on a few generated programs: exit
//! code 0, 1 or 2 (never a signal), each field's five files written whole or none, and
//! the files byte for byte the same as the in-process build.
//!
//! The generator (deterministic by seed, a SplitMix64 stream per case) covers: `let`
//! constants; random metrics `metric NAME(params) = index|intensity EXPR [within r < C |
//! within abs(y) < C]` over `r x y phi`, parameters, `let`s and constants, the builtins
//! `sqrt exp ln pow sin cos tan atan2 acosh abs min max clamp deflection` and every
//! operator; laws about them (`period across y` on profiles of y); behaviours with
//! words and typed slots; fields with frames of 20–120 px a side (in `px` or as lengths), pixel sizes, origins, robot and projector
//! settings (gamma, floor, white max/percentile/value, dither) and background; whole-field
//! placements (`rally`, `orbit`, `stay`, `oscillate with gradient …`, direct metric
//! calls) and lenses (`turn … in lens`, `turn … in kim lens`, `focus in lens`,
//! `retroreflect in lens`, direct calls, random lens metrics) with `rotate`/`compose`;
//! regions from random simple polygons (star-shaped from sorted angles and random radii,
//! rectangles, L-shapes; rotated, either winding) mapped to disk, strip or rectangle with
//! valid ends and corners, with exits and placements at physical or `virtual` points; and
//! verify blocks (`model`, `robot at`, `robots N at|from … to|grid …` with `heading`,
//! `spread`, `for`) with every expectation and quantifier.
//!
//! Knobs (environment variables):
//! - `STMC_FUZZ_CASES` (default 300), `STMC_FUZZ_SEED` (default 0x5eed, decimal or 0x…);
//! - `STMC_FUZZ_CASE_SEED=0x…` runs only that case and prints its program;
//! - `STMC_FUZZ_TIME_S=N` stops after N seconds (the count run is reported);
//! - `STMC_FUZZ_PRINT=1` prints every program; `STMC_FUZZ_HANG_S`, `STMC_FUZZ_WRITE_EVERY`;
//! - `STMC_FUZZ_STRICT=1` fails on the failures already reported (`KNOWN`, each with an
//!   `#[ignore]`d reproducer at the end of this file) too; `STMC_FUZZ_CLI_CASES`
//!   (default 4) is the number of programs the binary test runs.
//!
//! About 15 % of programs are "wild": sizes, times and settings sometimes scaled to
//! extremes (0, 1e-9 … 1e300) and literals like `1e300` in metric bodies.
//!
//! A long run (see tests/README.md):
//!
//! ```text
//! STMC_FUZZ_CASES=1000000 STMC_FUZZ_SEED=7 cargo test --release --test build_fuzz -- --nocapture
//! ```

mod common;

use std::collections::BTreeMap;
use std::panic::{self, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use stmc::build::build_field;
use stmc::diagnostic::Diagnostic;
use stmc::resolve::{self, SearchPath};
use stmc::source::Sources;

// ---------------------------------------------------------------- random numbers

/// SplitMix64: tiny, fast, and the same stream on every platform.
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Rng {
        Rng(seed)
    }

    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        mix(self.0)
    }

    /// Uniform in `0..n` (`n > 0`).
    fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }

    /// Uniform in `lo..=hi`.
    fn int(&mut self, lo: i64, hi: i64) -> i64 {
        lo + (self.next_u64() % (hi - lo + 1) as u64) as i64
    }

    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }

    fn pick<'a, T>(&mut self, xs: &'a [T]) -> &'a T {
        &xs[self.below(xs.len())]
    }
}

fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The seed of case `i` of a run with seed `base`.
fn case_seed(base: u64, i: u64) -> u64 {
    mix(base ^ i.wrapping_mul(0xd134_2543_de82_ef95).wrapping_add(1))
}

// ---------------------------------------------------------------- the generator

/// A number as `.stm` writes it: at most `digits` decimals, trailing zeros dropped.
fn num(v: f64, digits: usize) -> String {
    if v != 0.0 && !(1e-3..1e7).contains(&v.abs()) {
        return format!("{v:e}");
    }
    let s = format!("{v:.digits$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" { "0".into() } else { s }
}

#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Number,
    Angle,
}

/// Where a placed metric differs from 1.
#[derive(Clone, Copy, PartialEq)]
enum Foot {
    Whole,
    /// `within r < C`
    Disk(f64),
    /// `within abs(y) < C`
    Band,
}

struct MetricInfo {
    name: String,
    params: Vec<Kind>,
    foot: Foot,
}

enum Item {
    Word(&'static str),
    Slot(Kind),
}

struct BehaviourInfo {
    name: String,
    items: Vec<Item>,
    foot: Foot,
}

/// The frame in physical µm: `[x0, x1] × [y0, y1]`, and the pixel size.
#[derive(Clone, Copy)]
struct Frame {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
    px: f64,
}

impl Frame {
    fn w(&self) -> f64 {
        self.x1 - self.x0
    }
    fn h(&self) -> f64 {
        self.y1 - self.y0
    }
    fn side(&self) -> f64 {
        self.w().min(self.h())
    }
}

/// What verify blocks may refer to in a field.
struct Scope {
    frame: Frame,
    /// Points robots may start at and targets may lie at (inside regions, if any).
    spots: Vec<(f64, f64, f64)>,
    whole_count: usize,
    exits: Vec<String>,
    has_regions: bool,
}

struct Gen {
    rng: Rng,
    out: String,
    plain_lets: Vec<String>,
    angle_lets: Vec<String>,
    metrics: Vec<MetricInfo>,
    behaviours: Vec<BehaviourInfo>,
    /// Programs with extreme values (tiny, huge, zero) here and there.
    wild: bool,
}

const WORDS: &[&str] = &["with", "and", "gain", "sway", "in", "lens", "twist", "of"];

impl Gen {
    fn new(seed: u64) -> Gen {
        Gen {
            rng: Rng::new(seed),
            out: String::new(),
            plain_lets: Vec::new(),
            angle_lets: Vec::new(),
            metrics: Vec::new(),
            behaviours: Vec::new(),
            wild: false,
        }
    }

    /// A factor for a size, time or setting: 1, or in a wild program sometimes extreme.
    fn k(&mut self) -> f64 {
        if self.wild && self.rng.chance(0.2) {
            *self
                .rng
                .pick(&[0.0, 1e-9, 1e-4, 1e-2, 1e2, 1e4, 1e9, 1e300])
        } else {
            1.0
        }
    }

    fn line(&mut self, indent: usize, s: &str) {
        for _ in 0..indent {
            self.out.push_str("  ");
        }
        self.out.push_str(s);
        if self.rng.chance(0.03) {
            self.out.push_str("   # a comment");
        }
        self.out.push('\n');
    }

    fn program(mut self) -> String {
        self.wild = self.rng.chance(0.15);
        self.line(0, "use lenses");
        for i in 0..self.rng.below(3) {
            if self.rng.chance(0.6) {
                let v = num(self.rng.range(-2.0, 2.0), 3);
                self.line(0, &format!("let K{i} = {v}"));
                self.plain_lets.push(format!("K{i}"));
            } else {
                let v = num(self.rng.range(-180.0, 180.0), 1);
                self.line(0, &format!("let T{i} = {v} deg"));
                self.angle_lets.push(format!("T{i}"));
            }
        }
        for i in 0..self.rng.below(4) {
            self.metric(i);
        }
        let fields = if self.rng.chance(0.15) { 2 } else { 1 };
        for i in 0..fields {
            self.field(i);
        }
        self.out
    }

    // ------------------------------------------------------------ expressions

    fn literal(&mut self) -> String {
        if self.wild && self.rng.chance(0.1) {
            return self
                .rng
                .pick(&["1e300", "1e-300", "0", "1e16", "0.0"])
                .to_string();
        }
        match self.rng.below(8) {
            0 => num(self.rng.range(0.0, 3.0), 2),
            1 => format!("{}", self.rng.int(0, 5)),
            2 => format!(".{}", self.rng.int(1, 9)),
            3 => format!("{}e-{}", self.rng.int(1, 9), self.rng.int(1, 3)),
            4 => format!("{}E1", num(self.rng.range(0.0, 1.0), 2)),
            5 => "pi".into(),
            6 => "e".into(),
            _ => num(self.rng.range(0.0, 1.0), 3),
        }
    }

    fn atom(&mut self, vars: &[String]) -> String {
        let k = self.rng.below(10);
        if k < 5 && !vars.is_empty() {
            self.rng.pick(vars).clone()
        } else if k == 5 && !self.plain_lets.is_empty() {
            self.rng.pick(&self.plain_lets).clone()
        } else {
            self.literal()
        }
    }

    /// A metric body expression over `vars` (coordinates and parameters).
    fn expr(&mut self, depth: u32, vars: &[String]) -> String {
        if depth == 0 || self.rng.chance(0.25) {
            return self.atom(vars);
        }
        let d = depth - 1;
        match self.rng.below(12) {
            0..=4 => {
                let op = *self.rng.pick(&["+", "-", "*", "/", "^", "+", "*"]);
                let (a, b) = (self.expr(d, vars), self.expr(d, vars));
                if op == "^" {
                    // Keep powers tame most of the time: small exponents.
                    let b = if self.rng.chance(0.7) {
                        self.literal()
                    } else {
                        b
                    };
                    format!("({a})^{b}")
                } else if self.rng.chance(0.5) {
                    format!("({a} {op} {b})")
                } else {
                    format!("{a} {op} {b}")
                }
            }
            5 => format!("-{}", self.expr(d, vars)),
            6 => format!("({})", self.expr(d, vars)),
            _ => {
                let f = *self.rng.pick(&[
                    "sqrt", "exp", "ln", "pow", "sin", "cos", "tan", "atan2", "acosh", "abs",
                    "min", "max", "clamp",
                ]);
                let n = match f {
                    "pow" | "atan2" | "min" | "max" => 2,
                    "clamp" => 3,
                    _ => 1,
                };
                let args: Vec<String> = (0..n).map(|_| self.expr(d, vars)).collect();
                format!("{f}({})", args.join(", "))
            }
        }
    }

    // ------------------------------------------------------------ definitions

    fn metric(&mut self, i: usize) {
        let name = format!("m{i}");
        let mut params = Vec::new();
        let mut decl = Vec::new();
        let mut vars: Vec<String> = ["r", "x", "y", "phi", "r", "r"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let mut angle_param = None;
        for j in 0..self.rng.below(3) {
            if self.rng.chance(0.6) {
                params.push(Kind::Number);
                let p = format!("p{j}");
                decl.push(if self.rng.chance(0.3) {
                    format!("{p}: number")
                } else {
                    p.clone()
                });
                vars.push(p);
            } else {
                params.push(Kind::Angle);
                let p = format!("t{j}");
                decl.push(format!("{p}: angle"));
                angle_param = Some(p.clone());
                vars.push(p);
            }
        }
        let head = if params.is_empty() && self.rng.chance(0.5) {
            format!("metric {name}")
        } else {
            format!("metric {name}({})", decl.join(", "))
        };
        let foot = match self.rng.below(10) {
            0..=4 => Foot::Whole,
            5..=8 => Foot::Disk(*self.rng.pick(&[1.0, 1.0, 0.5, 0.8, 1.5])),
            _ => Foot::Band,
        };
        let intensity = self.rng.chance(0.3);
        let kind = if intensity { "intensity" } else { "index" };
        let depth = self.rng.int(1, 4) as u32;
        let e = self.expr(depth, &vars);
        let body = match foot {
            // Mostly a lens that reaches 1 at its rim, so it joins the background.
            Foot::Disk(c) if self.rng.chance(0.7) => {
                format!("1 + ({} - r) * ({e})", num(c, 2))
            }
            Foot::Band if self.rng.chance(0.7) => format!("1 + (0.5 - abs(y)) * ({e})"),
            Foot::Disk(_) if self.rng.chance(0.2) && angle_param.is_some() => {
                format!("deflection({}, r)", angle_param.clone().unwrap_or_default())
            }
            // Whole-field metrics: often positive and bounded.
            Foot::Whole if self.rng.chance(0.5) => {
                let a = num(self.rng.range(1.05, 2.0), 2);
                let f = *self.rng.pick(&["sin", "cos"]);
                format!("{a} + {f}({e})")
            }
            _ => e,
        };
        let within = match foot {
            Foot::Whole => String::new(),
            Foot::Disk(c) => format!(" within r < {}", num(c, 2)),
            Foot::Band => " within abs(y) < 0.5".into(),
        };
        self.line(0, &format!("{head} = {kind} {body}{within}"));
        // A profile along y: what `period across y` is about.
        let profile = !matches!(foot, Foot::Disk(_))
            && !body
                .split(|c: char| !c.is_ascii_alphanumeric() && c != '_')
                .any(|w| matches!(w, "r" | "x" | "phi"));
        if self.rng.chance(0.15) {
            let law = match self.rng.below(5) {
                0 => "converges".to_string(),
                1 => "returns after 2 * pi".into(),
                2 => format!("period 2 * pi / {}", num(self.rng.range(0.5, 2.0), 2)),
                3 if profile => "period across y".into(),
                _ => match &angle_param {
                    Some(t) => format!("turns {t}"),
                    None => "turns 90 deg".into(),
                },
            };
            self.line(0, &format!("law {name}: {law}"));
        }
        if self.rng.chance(0.7) {
            self.behaviour(&name, &params, foot);
        }
        self.metrics.push(MetricInfo { name, params, foot });
    }

    fn behaviour(&mut self, metric: &str, params: &[Kind], foot: Foot) {
        let name = format!("act{}", self.behaviours.len());
        let mut items = Vec::new();
        let mut pattern = Vec::new();
        let mut args = Vec::new();
        for (j, &k) in params.iter().enumerate() {
            if self.rng.chance(0.2) {
                args.push(self.arg_value(k, false));
                continue;
            }
            if self.rng.chance(0.6) {
                let w = *self.rng.pick(WORDS);
                items.push(Item::Word(w));
                pattern.push(w.to_string());
            }
            let s = format!("s{j}");
            let ty = if k == Kind::Angle { "angle" } else { "number" };
            pattern.push(format!("{s}: {ty}"));
            items.push(Item::Slot(k));
            args.push(if k == Kind::Number && self.rng.chance(0.3) {
                format!("{s} * 2")
            } else {
                s
            });
        }
        if self.rng.chance(0.3) {
            let w = *self.rng.pick(WORDS);
            items.push(Item::Word(w));
            pattern.push(w.to_string());
        }
        let target = if params.is_empty() {
            metric.to_string()
        } else {
            format!("{metric}({})", args.join(", "))
        };
        let mut head = format!("behaviour {name}");
        for p in &pattern {
            head.push(' ');
            head.push_str(p);
        }
        self.line(0, &format!("{head} = {target}"));
        self.behaviours.push(BehaviourInfo { name, items, foot });
    }

    /// A value for a parameter: inside a call (`bare`) any expression, in a phrase a
    /// quantity or a parenthesised expression.
    fn arg_value(&mut self, k: Kind, phrase: bool) -> String {
        let v = match k {
            Kind::Number => num(self.rng.range(-0.5, 2.0), 2),
            Kind::Angle => match self.rng.below(6) {
                0 if !self.angle_lets.is_empty() => self.rng.pick(&self.angle_lets).clone(),
                1 => format!("{} rad", num(self.rng.range(-3.0, 3.0), 3)),
                2 => format!("{} deg", self.rng.pick(&[0, 180, -180, 90, 360, 45])),
                _ => format!("{} deg", num(self.rng.range(-170.0, 170.0), 1)),
            },
        };
        if phrase && (v.starts_with('-') || self.angle_lets.contains(&v)) {
            format!("({v})")
        } else {
            v
        }
    }

    /// A phrase that places a metric: the library's behaviours, direct calls, or the
    /// program's own. `lens` asks for a metric with a footprint (mostly).
    fn phrase(&mut self, lens: bool) -> (String, Foot) {
        let own =
            self.rng.chance(0.35) && (!self.metrics.is_empty() || !self.behaviours.is_empty());
        if own {
            let want = |f: Foot| (f != Foot::Whole) == lens;
            let bs: Vec<usize> = (0..self.behaviours.len())
                .filter(|&i| want(self.behaviours[i].foot))
                .collect();
            let ms: Vec<usize> = (0..self.metrics.len())
                .filter(|&i| want(self.metrics[i].foot))
                .collect();
            if !bs.is_empty() && (ms.is_empty() || self.rng.chance(0.5)) {
                let i = *self.rng.pick(&bs);
                let mut s = self.behaviours[i].name.clone();
                let foot = self.behaviours[i].foot;
                let kinds: Vec<Option<Kind>> = self.behaviours[i]
                    .items
                    .iter()
                    .map(|it| match it {
                        Item::Word(_) => None,
                        Item::Slot(k) => Some(*k),
                    })
                    .collect();
                let words: Vec<&str> = self.behaviours[i]
                    .items
                    .iter()
                    .filter_map(|it| match it {
                        Item::Word(w) => Some(*w),
                        Item::Slot(_) => None,
                    })
                    .collect();
                let mut w = words.into_iter();
                for k in kinds {
                    s.push(' ');
                    match k {
                        None => s.push_str(w.next().unwrap_or("with")),
                        Some(k) => {
                            let v = self.arg_value(k, true);
                            s.push_str(&v);
                        }
                    }
                }
                return (s, foot);
            }
            if !ms.is_empty() {
                let i = *self.rng.pick(&ms);
                let params: Vec<Kind> = self.metrics[i].params.clone();
                let name = self.metrics[i].name.clone();
                let foot = self.metrics[i].foot;
                if params.is_empty() {
                    return (name, foot);
                }
                let args: Vec<String> = params.iter().map(|&k| self.arg_value(k, false)).collect();
                return (format!("{name}({})", args.join(", ")), foot);
            }
        }
        if lens {
            let theta = self.arg_value(Kind::Angle, true);
            let s = match self.rng.below(8) {
                0 | 1 => format!("turn {theta} in lens"),
                2 => format!("turn {theta} in kim lens"),
                3 => "retroreflect in lens".into(),
                4 => "focus in lens".into(),
                5 => format!("eaton({})", self.arg_value(Kind::Angle, false)),
                6 => format!("kim({})", self.arg_value(Kind::Angle, false)),
                _ => self.rng.pick(&["luneburg", "retroreflector"]).to_string(),
            };
            (s, Foot::Disk(1.0))
        } else {
            let g = num(self.rng.range(0.1, 2.0), 2);
            let s = match self.rng.below(9) {
                0 | 1 => "rally".to_string(),
                2 => "orbit".into(),
                3 => "patrol".into(),
                4 => "stay".into(),
                5 => format!("oscillate with gradient {g}"),
                6 => format!("grin({g})"),
                _ => self
                    .rng
                    .pick(&["fisheye", "proportional", "uniform"])
                    .to_string(),
            };
            (s, Foot::Whole)
        }
    }

    // ------------------------------------------------------------ fields

    /// A physical point, in one of the ways a program may write it.
    fn point(&mut self, f: &Frame, x: f64, y: f64) -> String {
        match self.rng.below(6) {
            0 | 1 => format!("({}, {}) um", num(x, 1), num(y, 1)),
            2 => format!("({}, {}) mm", num(x / 1e3, 4), num(y / 1e3, 4)),
            3 => format!("({} um, {} mm)", num(x, 1), num(y / 1e3, 4)),
            4 => format!("({}, {}) px", num(x / f.px, 2), num(y / f.px, 2)),
            _ if x.abs() < 1e-9 && y.abs() < 1e-9 => "(0, 0)".into(),
            _ => format!("({}, {}) um", num(x, 2), num(y, 2)),
        }
    }

    fn length(&mut self, f: &Frame, um: f64) -> String {
        let um = um * self.k();
        match self.rng.below(4) {
            0 => format!("{} mm", num(um / 1e3, 4)),
            1 => format!("{} px", num(um / f.px, 2)),
            _ => format!("{} um", num(um, 1)),
        }
    }

    fn field(&mut self, index: usize) {
        let name = format!("f{index}");
        self.line(0, &format!("field {name} {{"));
        let w = self.rng.int(20, 120);
        let h = self.rng.int(20, 120);
        let px = *self.rng.pick(&[2.0, 2.5, 4.0, 5.0, 8.0, 10.0, 20.0]) * self.k();
        let mut stmts: Vec<String> = Vec::new();
        if self.rng.chance(0.2) && px == f64::floor(px) {
            stmts.push(format!("frame {} um x {} um", w as f64 * px, h as f64 * px));
        } else {
            stmts.push(format!("frame {w} x {h} px"));
        }
        let (w, h) = (w as f64, h as f64);
        let pixel = match self.rng.below(3) {
            0 => format!("pixel {} mm", num(px / 1e3, 4)),
            _ => format!("pixel {} um", num(px, 2)),
        };
        stmts.push(pixel);
        let (wu, hu) = (w * px, h * px);
        let frame = match self.rng.below(6) {
            0 => {
                stmts.push("origin bottom left".into());
                Frame {
                    x0: 0.0,
                    x1: wu,
                    y0: 0.0,
                    y1: hu,
                    px,
                }
            }
            1 => {
                stmts.push("origin top left".into());
                Frame {
                    x0: 0.0,
                    x1: wu,
                    y0: -hu,
                    y1: 0.0,
                    px,
                }
            }
            2 => {
                let (ox, oy) = (
                    self.rng.range(0.0, wu).round(),
                    self.rng.range(0.0, hu).round(),
                );
                stmts.push(format!("origin ({}, {}) um", num(ox, 0), num(oy, 0)));
                Frame {
                    x0: -ox,
                    x1: wu - ox,
                    y0: -oy,
                    y1: hu - oy,
                    px,
                }
            }
            3 => {
                stmts.push(
                    self.rng
                        .pick(&["origin center", "origin centre"])
                        .to_string(),
                );
                Frame {
                    x0: -wu / 2.0,
                    x1: wu / 2.0,
                    y0: -hu / 2.0,
                    y1: hu / 2.0,
                    px,
                }
            }
            _ => Frame {
                x0: -wu / 2.0,
                x1: wu / 2.0,
                y0: -hu / 2.0,
                y1: hu / 2.0,
                px,
            },
        };
        if self.rng.chance(0.8) {
            let mut opts = Vec::new();
            if self.rng.chance(0.8) {
                let width = self.rng.range(0.5, 4.0) * px;
                let l = self.length(&frame, width);
                opts.push(format!("width {l}"));
            }
            if self.rng.chance(0.7) {
                let s = num(self.rng.range(5.0, 40.0), 1);
                opts.push(if self.rng.chance(0.8) {
                    format!("speed {s} um/s")
                } else {
                    format!("speed {} mm/s", num(self.rng.range(0.005, 0.04), 4))
                });
            }
            if self.rng.chance(0.2) {
                let v = self.rng.range(2.0, 20.0) * px;
                let l = self.length(&frame, v);
                opts.push(format!("min turn radius {l}"));
            }
            if self.rng.chance(0.2) {
                let v = self.rng.range(1.0, 3.0) * self.k();
                opts.push(format!("saturation {}", num(v, 2)));
            }
            if !opts.is_empty() {
                let sep = if self.rng.chance(0.8) { ", " } else { " " };
                stmts.push(format!("robot {}", opts.join(sep)));
            }
        }
        if self.rng.chance(0.2) {
            let v = self.rng.range(0.2, 3.0) * self.k();
            stmts.push(format!("background {}", num(v, 2)));
        }
        if self.rng.chance(0.5) {
            let mut opts = Vec::new();
            if self.rng.chance(0.6) {
                opts.push(format!("gamma {}", num(self.rng.range(0.5, 3.0), 2)));
            }
            if self.rng.chance(0.5) {
                opts.push(if self.rng.chance(0.7) {
                    format!("floor {}", num(self.rng.range(0.0, 0.3), 3))
                } else {
                    format!("floor {} %", num(self.rng.range(0.0, 20.0), 1))
                });
            }
            if self.rng.chance(0.6) {
                opts.push(match self.rng.below(3) {
                    0 => "white max".into(),
                    1 => format!("white percentile {} %", num(self.rng.range(50.0, 100.0), 1)),
                    _ => {
                        let v = self.rng.range(0.3, 4.0) * self.k();
                        format!("white {}", num(v, 2))
                    }
                });
            }
            if self.rng.chance(0.4) {
                let modes = ["none", "diffusion", "ordered"];
                opts.push(format!("dither {}", modes[self.rng.below(3)]));
            }
            if !opts.is_empty() {
                stmts.push(format!("projector {}", opts.join(", ")));
            }
        }
        // Settings in any order.
        for k in (1..stmts.len()).rev() {
            let j = self.rng.below(k + 1);
            stmts.swap(k, j);
        }
        for s in &stmts {
            self.line(1, s);
        }
        let scope = if self.rng.chance(0.4) {
            self.regions(&frame)
        } else {
            self.open_placements(&frame)
        };
        let blocks = self.rng.below(3);
        for b in 0..blocks {
            self.verify(&scope, b);
        }
        self.line(0, "}");
    }

    fn rotate_opt(&mut self) -> String {
        if self.rng.chance(0.2) {
            format!(" rotate {}", self.arg_value(Kind::Angle, false))
        } else {
            String::new()
        }
    }

    /// Placements in a field without regions: at most one or two whole-field
    /// behaviours and a few lenses that do not overlap (or say `compose`).
    fn open_placements(&mut self, f: &Frame) -> Scope {
        let mut whole_count = 0;
        let wholes = match self.rng.below(20) {
            0..=6 => 0,
            7..=18 => 1,
            _ => 2,
        };
        for _ in 0..wholes {
            let (phrase, foot) = self.phrase(false);
            let (x, y) = (self.rng.range(f.x0, f.x1), self.rng.range(f.y0, f.y1));
            let at = self.point(f, x, y);
            let scale = if self.rng.chance(0.6) {
                let v = self.rng.range(0.2, 1.0) * f.side();
                let l = self.length(f, v);
                format!(" scale {l}")
            } else {
                String::new()
            };
            let rot = self.rotate_opt();
            self.line(1, &format!("{phrase} at {at}{scale}{rot}"));
            if foot == Foot::Whole {
                whole_count += 1;
            }
        }
        let mut disks: Vec<(f64, f64, f64)> = Vec::new();
        let mut band = false;
        for k in 0..self.rng.below(4) {
            let (phrase, foot) = self.phrase(true);
            let reach = match foot {
                Foot::Disk(c) => c,
                _ => 1.0,
            };
            if foot == Foot::Band {
                if band || !disks.is_empty() {
                    continue;
                }
                band = true;
            }
            let mut placed = None;
            for _ in 0..20 {
                let r = self.rng.range(0.1, 0.4) * f.side();
                let (x, y) = (
                    self.rng.range(f.x0 + r, f.x1 - r),
                    self.rng.range(f.y0 + r, f.y1 - r),
                );
                if disks
                    .iter()
                    .all(|&(a, b, s)| (a - x).hypot(b - y) > s + r + 2.0 * f.px)
                {
                    placed = Some((x, y, r));
                    break;
                }
            }
            let compose = self.rng.chance(0.1);
            let Some((x, y, r)) = placed.or_else(|| {
                compose.then(|| (0.5 * (f.x0 + f.x1), 0.5 * (f.y0 + f.y1), 0.2 * f.side()))
            }) else {
                continue;
            };
            disks.push((x, y, r));
            let at = self.point(f, x, y);
            let radius = self.length(f, r / reach);
            let rot = self.rotate_opt();
            let comp = if compose { " compose" } else { "" };
            // Placement options come in any order.
            let line = if self.rng.chance(0.15) {
                format!("lens l{k}: {phrase} radius {radius}{rot} at {at}{comp}")
            } else {
                format!("lens l{k}: {phrase} at {at} radius {radius}{rot}{comp}")
            };
            self.line(1, &line);
        }
        let mut spots = Vec::new();
        for _ in 0..6 {
            let (x, y) = (
                self.rng.range(f.x0 + 0.1 * f.w(), f.x1 - 0.1 * f.w()),
                self.rng.range(f.y0 + 0.1 * f.h(), f.y1 - 0.1 * f.h()),
            );
            spots.push((x, y, 0.05 * f.side()));
        }
        Scope {
            frame: *f,
            spots,
            whole_count,
            exits: Vec::new(),
            has_regions: false,
        }
    }

    /// One or two regions side by side, each a random simple polygon with a map,
    /// exits and placements in its virtual domain.
    fn regions(&mut self, f: &Frame) -> Scope {
        let count = if self.rng.chance(0.25) { 2 } else { 1 };
        let mut spots = Vec::new();
        let mut exits = Vec::new();
        let mut whole_count = 0;
        let slot_w = f.w() / count as f64;
        for k in 0..count {
            let cx = f.x0 + slot_w * (k as f64 + 0.5);
            let cy = 0.5 * (f.y0 + f.y1);
            let (hx, hy) = (0.42 * slot_w, 0.42 * f.h());
            let (poly, inner) = self.polygon(cx, cy, hx, hy, f.px);
            let n = poly.len();
            self.line(1, &format!("region g{k} {{"));
            let pts: Vec<String> = poly
                .iter()
                .map(|&(x, y)| format!("({}, {})", num(x, 1), num(y, 1)))
                .collect();
            let sep = if self.rng.chance(0.3) { ", " } else { " " };
            self.line(2, &format!("boundary polygon {} um", pts.join(sep)));
            let map = match self.rng.below(4) {
                0 | 1 => {
                    if self.rng.chance(0.8) {
                        self.line(2, "map to disk");
                    }
                    0
                }
                2 if n >= 4 => {
                    let i = self.rng.below(n);
                    let j = (i + 2 + self.rng.below(n - 3)) % n;
                    self.line(2, &format!("map to strip ends {i}, {j}"));
                    1
                }
                3 if n >= 4 => {
                    let mut idx: Vec<usize> = (0..n).collect();
                    while idx.len() > 4 {
                        let r = self.rng.below(idx.len());
                        idx.remove(r);
                    }
                    let rot = self.rng.below(4);
                    idx.rotate_left(rot);
                    let s: Vec<String> = idx.iter().map(|i| i.to_string()).collect();
                    self.line(2, &format!("map to rectangle corners {}", s.join(", ")));
                    2
                }
                _ => 0,
            };
            if self.rng.chance(0.3) {
                let e = format!("x{k}");
                let side = self.rng.below(n);
                self.line(2, &format!("exit {e}: side {side}"));
                exits.push(e);
            }
            // The virtual domain's middle: disk (0, 0), strip (0, 1/2), rectangle (L/2, 1/2).
            let (vu, vv) = match map {
                0 => (0.0, 0.0),
                1 => (0.0, 0.5),
                _ => (0.45, 0.5),
            };
            let wholes = if self.rng.chance(0.6) { 1 } else { 0 };
            for _ in 0..wholes {
                let (phrase, foot) = self.phrase(false);
                let at = if self.rng.chance(0.5) {
                    let &(x, y, _) = self.rng.pick(&inner);
                    self.point(f, x, y)
                } else {
                    format!(
                        "virtual ({}, {})",
                        num(vu + self.rng.range(-0.2, 0.2), 2),
                        num(vv + self.rng.range(-0.2, 0.2), 2)
                    )
                };
                let scale = if self.rng.chance(0.5) {
                    format!(" scale {}", num(self.rng.range(0.2, 1.5), 2))
                } else {
                    String::new()
                };
                let rot = self.rotate_opt();
                self.line(2, &format!("{phrase} at {at}{scale}{rot}"));
                if foot == Foot::Whole {
                    whole_count += 1;
                }
            }
            if self.rng.chance(0.4) {
                let (phrase, foot) = self.phrase(true);
                let reach = match foot {
                    Foot::Disk(c) => c,
                    _ => 1.0,
                };
                let r = self.rng.range(0.1, 0.4) / reach;
                let rot = self.rotate_opt();
                let comp = if self.rng.chance(0.1) { " compose" } else { "" };
                self.line(
                    2,
                    &format!(
                        "lens l{k}: {phrase} at virtual ({}, {}) radius {}{rot}{comp}",
                        num(vu, 2),
                        num(vv, 2),
                        num(r, 3)
                    ),
                );
            }
            self.line(1, "}");
            spots.extend(inner);
        }
        Scope {
            frame: *f,
            spots,
            whole_count,
            exits,
            has_regions: true,
        }
    }

    /// A simple polygon inside the box `c ± (hx, hy)`, in µm, and points well inside
    /// it `(x, y, clearance)`.
    #[allow(clippy::type_complexity)]
    fn polygon(
        &mut self,
        cx: f64,
        cy: f64,
        hx: f64,
        hy: f64,
        px: f64,
    ) -> (Vec<(f64, f64)>, Vec<(f64, f64, f64)>) {
        let mut poly: Vec<(f64, f64)>;
        let mut inner: Vec<(f64, f64, f64)> = Vec::new();
        let rotate_by;
        match self.rng.below(4) {
            // Star-shaped about the centre: sorted angles, random radii.
            0 | 1 => {
                let n = self.rng.int(3, 8) as usize;
                let gaps = loop {
                    let g: Vec<f64> = (0..n).map(|_| 0.3 + self.rng.unit()).collect();
                    let s: f64 = g.iter().sum();
                    let g: Vec<f64> = g.iter().map(|x| x / s * std::f64::consts::TAU).collect();
                    if g.iter().all(|&x| x < 0.9 * std::f64::consts::PI) {
                        break g;
                    }
                };
                let mut a = self.rng.range(0.0, std::f64::consts::TAU);
                let mut rmin = f64::INFINITY;
                poly = Vec::new();
                for g in &gaps {
                    let r = self.rng.range(0.5, 1.0);
                    rmin = rmin.min(r);
                    poly.push((r * a.cos(), r * a.sin()));
                    a += g;
                }
                let maxgap = gaps.iter().cloned().fold(0.0, f64::max);
                let safe = rmin * (maxgap / 2.0).cos() * 0.5;
                inner.push((0.0, 0.0, safe));
                inner.push((0.4 * safe, -0.3 * safe, 0.3 * safe));
                rotate_by = 0.0;
                // Scale to the box.
                for p in poly.iter_mut() {
                    *p = (p.0 * hx, p.1 * hy);
                }
                for p in inner.iter_mut() {
                    *p = (p.0 * hx, p.1 * hy, p.2 * hx.min(hy));
                }
            }
            // An axis-aligned rectangle, maybe turned.
            2 => {
                let (w, h) = (self.rng.range(0.4, 1.0) * hx, self.rng.range(0.4, 1.0) * hy);
                poly = vec![(-w, -h), (w, -h), (w, h), (-w, h)];
                inner.push((0.0, 0.0, 0.5 * w.min(h)));
                inner.push((0.5 * w, 0.3 * h, 0.3 * w.min(h)));
                rotate_by = if self.rng.chance(0.3) {
                    self.rng.range(0.0, 1.5)
                } else {
                    0.0
                };
            }
            // An L: two legs of thickness t.
            _ => {
                let (w, h) = (self.rng.range(0.6, 1.0) * hx, self.rng.range(0.6, 1.0) * hy);
                let t = self.rng.range(0.3, 0.7);
                let (tx, ty) = (t * 2.0 * w, t * 2.0 * h);
                let (x0, y0) = (-w, -h);
                poly = vec![
                    (x0, y0),
                    (w, y0),
                    (w, y0 + ty),
                    (x0 + tx, y0 + ty),
                    (x0 + tx, h),
                    (x0, h),
                ];
                let c = 0.5 * tx.min(ty);
                inner.push((x0 + 0.5 * tx, y0 + 0.5 * ty, c));
                inner.push((
                    x0 + 0.5 * tx,
                    y0 + 0.5 * ty + 0.25 * (2.0 * h - ty),
                    0.5 * c,
                ));
                rotate_by = if self.rng.chance(0.3) {
                    self.rng.range(0.0, 1.5)
                } else {
                    0.0
                };
            }
        }
        let (s, c) = rotate_by.sin_cos();
        let turn = |x: f64, y: f64| (cx + c * x - s * y, cy + s * x + c * y);
        let mut poly: Vec<(f64, f64)> = poly.iter().map(|&(x, y)| turn(x, y)).collect();
        let inner = inner
            .iter()
            .map(|&(x, y, r)| {
                let (a, b) = turn(x, y);
                (a, b, r.max(px))
            })
            .collect();
        if self.rng.chance(0.3) {
            poly.reverse();
        }
        let k = self.rng.below(poly.len());
        poly.rotate_left(k);
        (poly, inner)
    }

    // ------------------------------------------------------------ verify

    fn duration(&mut self) -> String {
        let k = self.k().min(1.0);
        match self.rng.below(5) {
            0 => format!("{} min", num(self.rng.range(0.02, 0.5) * k, 2)),
            _ => format!("{} s", num(self.rng.range(1.0, 40.0) * k, 1)),
        }
    }

    fn robot_clauses(&mut self) -> String {
        let mut c = Vec::new();
        if self.rng.chance(0.8) {
            c.push(if self.rng.chance(0.8) {
                {
                    let v = self.rng.range(-180.0, 360.0) * self.k();
                    format!("heading {} deg", num(v, 1))
                }
            } else {
                format!("heading {} rad", num(self.rng.range(-3.0, 6.0), 2))
            });
        }
        if self.rng.chance(0.25) {
            c.push(format!("spread {} deg", num(self.rng.range(0.0, 180.0), 1)));
        }
        if self.rng.chance(0.9) {
            c.push(format!("for {}", self.duration()));
        }
        for k in (1..c.len()).rev() {
            let j = self.rng.below(k + 1);
            c.swap(k, j);
        }
        c.iter().map(|s| format!(" {s}")).collect()
    }

    fn spot(&mut self, s: &Scope) -> (f64, f64) {
        let &(x, y, r) = self.rng.pick(&s.spots);
        let a = self.rng.range(0.0, std::f64::consts::TAU);
        let d = self.rng.range(0.0, 0.8 * r);
        (x + d * a.cos(), y + d * a.sin())
    }

    fn verify(&mut self, s: &Scope, b: usize) {
        let f = s.frame;
        let name = if self.rng.chance(0.5) {
            format!(" v{b}")
        } else {
            String::new()
        };
        self.line(1, &format!("verify{name} {{"));
        if self.rng.chance(0.2) {
            let m = *self.rng.pick(&["finite", "geodesic"]);
            self.line(2, &format!("model {m}"));
        }
        let mut robots = 0i64;
        for _ in 0..self.rng.int(1, 2) {
            let (x, y) = self.spot(s);
            let p = self.point(&f, x, y);
            let clauses = self.robot_clauses();
            match self.rng.below(4) {
                0 => {
                    self.line(2, &format!("robot at {p}{clauses}"));
                    robots += 1;
                }
                1 => {
                    let n = self.rng.int(1, 4);
                    self.line(2, &format!("robots {n} at {p}{clauses}"));
                    robots += n;
                }
                2 => {
                    let n = self.rng.int(1, 4);
                    let (x2, y2) = self.spot(s);
                    let q = self.point(&f, x2, y2);
                    self.line(2, &format!("robots {n} from {p} to {q}{clauses}"));
                    robots += n;
                }
                _ => {
                    let (a, bb) = (self.rng.int(1, 2), self.rng.int(1, 2));
                    let (x2, y2) = self.spot(s);
                    let q = self.point(&f, x2, y2);
                    self.line(
                        2,
                        &format!("robots {} grid {a} x {bb} from {p} to {q}{clauses}", a * bb),
                    );
                    robots += a * bb;
                }
            }
        }
        for _ in 0..self.rng.int(1, 3) {
            let on = match self.rng.below(8) {
                0 => "on field ",
                1 => "on image ",
                _ => "",
            };
            let q = match self.rng.below(8) {
                0 | 1 => "all ".to_string(),
                2 => "none ".into(),
                3 => format!("at least {} ", self.rng.int(0, robots)),
                4 => format!("at least {} % ", num(self.rng.range(0.0, 100.0), 1)),
                _ => String::new(),
            };
            let e = match self.rng.below(8) {
                0 | 1 => {
                    let within = if self.rng.chance(0.7) {
                        let v = self.rng.range(2.0, 20.0) * f.px;
                        let l = self.length(&f, v);
                        format!(" within {l}")
                    } else {
                        String::new()
                    };
                    let of = if s.whole_count != 1 || self.rng.chance(0.5) {
                        let (x, y) = self.spot(s);
                        format!(" of {}", self.point(&f, x, y))
                    } else {
                        String::new()
                    };
                    format!("arrive{within}{of}")
                }
                2 => "no wall contact".into(),
                3 => format!(
                    "turned {} deg within {} deg",
                    num(self.rng.range(-180.0, 180.0), 1),
                    num(self.rng.range(0.5, 30.0), 1)
                ),
                4 => {
                    let v = self.rng.range(1.0, 10.0) * f.px;
                    let l = self.length(&f, v);
                    format!("returns to start within {l}")
                }
                5 => format!(
                    "period {} s within {} s",
                    num(self.rng.range(1.0, 30.0), 1),
                    num(self.rng.range(0.1, 5.0), 1)
                ),
                6 => "leaves frame".into(),
                _ => {
                    let mut names: Vec<String> = ["left", "right", "top", "bottom"]
                        .iter()
                        .map(|s| s.to_string())
                        .collect();
                    names.extend(s.exits.iter().cloned());
                    if s.has_regions && !s.exits.is_empty() && self.rng.chance(0.6) {
                        names = s.exits.clone();
                    }
                    let by = *self.rng.pick(&["by", "through"]);
                    format!("leaves {by} {}", self.rng.pick(&names))
                }
            };
            self.line(2, &format!("expect {on}{q}{e}"));
        }
        self.line(1, "}");
    }
}

/// Failures already reported, each with the ignored test that reproduces it: a
/// signature containing the pattern is counted and printed, but fails the run only
/// with `STMC_FUZZ_STRICT=1`. Remove an entry with its fix.
const KNOWN: &[(&[&str], &str)] = &[];

/// The program of one case.
fn generate(seed: u64) -> String {
    Gen::new(seed).program()
}

// ---------------------------------------------------------------- running a case

/// What happened to one program (when nothing went wrong).
#[derive(Default)]
struct Tally {
    resolved: bool,
    /// Codes of the resolve errors.
    resolve_codes: Vec<&'static str>,
    fields: usize,
    built: usize,
    /// Codes of the errors that stopped a field.
    build_codes: Vec<&'static str>,
    robots: usize,
}

/// Something went wrong: a kind (for deduplication) and a description.
#[derive(Debug)]
struct Failure {
    signature: String,
    detail: String,
}

fn failure(signature: impl Into<String>, detail: impl Into<String>) -> Failure {
    Failure {
        signature: signature.into(),
        detail: detail.into(),
    }
}

/// Every panic message since the last call (panics on rayon workers included).
static PANICS: Mutex<Vec<String>> = Mutex::new(Vec::new());
/// While set, panics on the fuzz test's threads are recorded quietly.
static QUIET: AtomicBool = AtomicBool::new(false);

fn install_panic_hook() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let previous = panic::take_hook();
        panic::set_hook(Box::new(move |info| {
            let thread = std::thread::current();
            // The fuzz test's thread and the (unnamed) rayon workers; not other tests.
            let ours = thread
                .name()
                .is_none_or(|n| n == "main" || n.contains("fuzz_builds"));
            if QUIET.load(Ordering::SeqCst) && ours {
                // Where in the project it panicked: the first frame of ours (the
                // location may be in `core`, e.g. `f64::clamp`).
                let trace = std::backtrace::Backtrace::force_capture().to_string();
                let frame = trace
                    .lines()
                    .filter_map(|l| l.trim().split_once(": ").map(|(_, f)| f))
                    .find(|f| {
                        ["stmc::", "sc::", "ode::"].iter().any(|p| f.starts_with(p))
                            && !f.contains("build_fuzz")
                    })
                    .map(|f| f.rsplit_once("::h").map_or(f, |(a, _)| a).to_string())
                    .unwrap_or_else(|| "?".into());
                let payload = info.payload();
                let message = payload
                    .downcast_ref::<String>()
                    .map(String::as_str)
                    .or_else(|| payload.downcast_ref::<&str>().copied())
                    .unwrap_or("(non-string payload)");
                let location = info
                    .location()
                    .map_or("?".to_string(), |l| format!("{}:{}", l.file(), l.line()));
                if let Ok(mut p) = PANICS.lock() {
                    p.push(format!("{message}\n  at {location}\n  in {frame}"));
                }
            } else {
                previous(info);
            }
        }));
    });
}

fn code_name(d: &Diagnostic) -> &'static str {
    d.code.map_or("(none)", |c| c.as_str())
}

/// Digits replaced, so that one bug is one signature whatever the values.
fn normalise(s: &str) -> String {
    let first = s.lines().next().unwrap_or("");
    let mut out = String::new();
    let mut last_digit = false;
    for ch in first.chars().take(160) {
        if ch.is_ascii_digit() {
            if !last_digit {
                out.push('#');
            }
            last_digit = true;
        } else {
            out.push(ch);
            last_digit = false;
        }
    }
    out
}

fn check_spans(diags: &[Diagnostic], sources: &Sources, stage: &str) -> Result<(), Failure> {
    for d in diags {
        for l in &d.labels {
            let len = sources.text(l.span.file).len() as u32;
            if !(l.span.lo <= l.span.hi && l.span.hi <= len) {
                return Err(failure(
                    format!("{stage} span outside its file: {}", code_name(d)),
                    format!("span {:?} in a file of {len} bytes: {}", l.span, d.message),
                ));
            }
        }
    }
    Ok(())
}

/// Resolve and build a program (each field twice); write outputs to `write` if given.
fn run_program(text: &str, write: Option<&Path>) -> Result<Tally, Failure> {
    let mut tally = Tally::default();
    let mut sources = Sources::new();
    let out = resolve::resolve_bytes(
        &mut sources,
        "fuzz.stm",
        None,
        text.as_bytes().to_vec(),
        &SearchPath::default(),
    );
    check_spans(&out.diagnostics, &sources, "resolve")?;
    if out.has_errors() {
        tally.resolve_codes = out
            .diagnostics
            .iter()
            .filter(|d| d.is_error())
            .map(code_name)
            .collect();
        return Ok(tally);
    }
    tally.resolved = true;
    let mut expected: Vec<String> = Vec::new();
    for field in &out.program.fields {
        tally.fields += 1;
        let first = build_field(&out.program, field, &|| {});
        let second = build_field(&out.program, field, &|| {});
        match (&first, &second) {
            (Ok(a), Ok(b)) => {
                let (ea, eb) = (a.encode(field), b.encode(field));
                let names = ["png", "16.png", "report.json", "report.md", "paths.png"];
                for k in 0..5 {
                    if ea[k] != eb[k] {
                        let at = ea[k].iter().zip(&eb[k]).position(|(x, y)| x != y);
                        return Err(failure(
                            format!("nondeterministic {}", names[k]),
                            format!(
                                "field `{}`: {} differs between two builds ({} vs {} bytes, first difference at {at:?})",
                                field.name,
                                names[k],
                                ea[k].len(),
                                eb[k].len()
                            ),
                        ));
                    }
                }
                check_spans(&a.warnings, &sources, "warning")?;
                tally.built += 1;
                tally.robots += a.verification.robots.len();
                if let Some(dir) = write {
                    let paths = a.write(field, dir).map_err(|e| {
                        failure("write failed", format!("field `{}`: {e}", field.name))
                    })?;
                    for p in paths {
                        expected.push(p.file_name().unwrap().to_string_lossy().into_owned());
                    }
                }
            }
            (Err(a), Err(b)) => {
                let ma: Vec<&str> = a.iter().map(|d| d.message.as_str()).collect();
                let mb: Vec<&str> = b.iter().map(|d| d.message.as_str()).collect();
                if ma != mb {
                    return Err(failure(
                        "nondeterministic build errors",
                        format!("field `{}`: {ma:?} vs {mb:?}", field.name),
                    ));
                }
                check_spans(a, &sources, "build")?;
                tally
                    .build_codes
                    .extend(a.iter().filter(|d| d.is_error()).map(code_name));
            }
            _ => {
                return Err(failure(
                    "nondeterministic build result",
                    format!(
                        "field `{}`: one build failed, the other did not",
                        field.name
                    ),
                ));
            }
        }
    }
    if let Some(dir) = write {
        let mut found: Vec<String> = match std::fs::read_dir(dir) {
            Ok(entries) => entries
                .flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect(),
            Err(_) => Vec::new(),
        };
        found.sort();
        expected.sort();
        if found != expected {
            return Err(failure(
                "written files incomplete or extra",
                format!("expected {expected:?}, found {found:?}"),
            ));
        }
    }
    Ok(tally)
}

/// Run one program, turning a panic into a failure.
fn run_case(text: &str, write: Option<&Path>) -> Result<Tally, Failure> {
    PANICS.lock().unwrap().clear();
    let result = panic::catch_unwind(AssertUnwindSafe(|| run_program(text, write)));
    match result {
        Ok(r) => r,
        Err(payload) => {
            let msg = payload
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "(non-string payload)".into());
            let hooked = PANICS.lock().unwrap().first().cloned().unwrap_or(msg);
            let sig = hooked.lines().map(normalise).collect::<Vec<_>>().join(" ");
            Err(failure(format!("panic: {sig}"), hooked))
        }
    }
}

/// Drop lines (then single lines) while the program still fails the same way.
fn minimise(text: &str, signature: &str, budget: usize) -> String {
    let mut lines: Vec<&str> = text.lines().collect();
    let mut tries = 0;
    let fails = |lines: &[&str]| {
        let program = lines.join("\n") + "\n";
        matches!(run_case(&program, None), Err(f) if f.signature == signature)
    };
    // Whole blocks first (`{` to its `}`), innermost last.
    let mut i = 0;
    while i < lines.len() && tries < budget {
        if lines[i].trim_end().ends_with('{') {
            let mut depth = 0i32;
            let mut end = None;
            for (j, l) in lines.iter().enumerate().skip(i) {
                depth += l.matches('{').count() as i32 - l.matches('}').count() as i32;
                if depth == 0 {
                    end = Some(j);
                    break;
                }
            }
            if let Some(end) = end {
                let candidate: Vec<&str> = lines[..i]
                    .iter()
                    .chain(&lines[end + 1..])
                    .copied()
                    .collect();
                tries += 1;
                if fails(&candidate) {
                    lines = candidate;
                    continue;
                }
            }
        }
        i += 1;
    }
    let mut chunk = (lines.len() / 2).max(1);
    loop {
        let mut changed = false;
        let mut i = 0;
        while i < lines.len() && tries < budget {
            let end = (i + chunk).min(lines.len());
            let candidate: Vec<&str> = lines[..i].iter().chain(&lines[end..]).copied().collect();
            tries += 1;
            if fails(&candidate) {
                lines = candidate;
                changed = true;
            } else {
                i += chunk;
            }
        }
        if tries >= budget || (chunk == 1 && !changed) {
            break;
        }
        if !changed {
            chunk = (chunk / 2).max(1);
        }
    }
    lines.join("\n") + "\n"
}

fn env_u64(name: &str, default: u64) -> u64 {
    match std::env::var(name) {
        Ok(v) => {
            let v = v.trim().replace('_', "");
            let parsed = match v.strip_prefix("0x") {
                Some(hex) => u64::from_str_radix(hex, 16),
                None => v.parse(),
            };
            parsed.unwrap_or_else(|_| panic!("{name}={v} is not a number"))
        }
        Err(_) => default,
    }
}

fn temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("stmc-fuzz-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

// ---------------------------------------------------------------- the tests

#[test]
fn fuzz_builds() {
    install_panic_hook();
    let cases = env_u64("STMC_FUZZ_CASES", 300);
    let base = env_u64("STMC_FUZZ_SEED", 0x5eed);
    let only = std::env::var("STMC_FUZZ_CASE_SEED")
        .ok()
        .map(|_| env_u64("STMC_FUZZ_CASE_SEED", 0));
    let print = std::env::var("STMC_FUZZ_PRINT").is_ok() || only.is_some();
    let hang = Duration::from_secs(env_u64("STMC_FUZZ_HANG_S", 120));
    let write_every = env_u64("STMC_FUZZ_WRITE_EVERY", 16).max(1);
    let budget = std::env::var("STMC_FUZZ_TIME_S")
        .ok()
        .map(|_| Duration::from_secs(env_u64("STMC_FUZZ_TIME_S", 0)));
    let dir = temp_dir("write");

    // The watchdog: a case that runs too long is a hang; print it and stop the run.
    let current: Arc<Mutex<Option<(Instant, u64, String)>>> = Arc::new(Mutex::new(None));
    {
        let current = Arc::clone(&current);
        std::thread::spawn(move || {
            loop {
                std::thread::sleep(Duration::from_millis(500));
                if let Some((since, seed, text)) = current.lock().unwrap().as_ref()
                    && since.elapsed() > hang
                {
                    eprintln!(
                        "build fuzzer: case seed {seed:#x} still running after {:?}: a hang\n{text}",
                        hang
                    );
                    std::process::exit(101);
                }
            }
        });
    }

    let seeds: Vec<u64> = match only {
        Some(s) => vec![s],
        None => (0..cases).map(|i| case_seed(base, i)).collect(),
    };
    let start = Instant::now();
    let mut slow: Vec<(u64, f64)> = Vec::new();
    let (mut resolved, mut fields, mut built, mut robots, mut written) =
        (0u64, 0u64, 0u64, 0u64, 0u64);
    let mut resolve_codes: BTreeMap<&'static str, u64> = BTreeMap::new();
    let mut build_codes: BTreeMap<&'static str, u64> = BTreeMap::new();
    let mut failures: BTreeMap<String, (u64, u64, String, String)> = BTreeMap::new();
    let mut slowest = (Duration::ZERO, 0u64);
    let mut last_report = Instant::now();
    QUIET.store(true, Ordering::SeqCst);
    let mut done = 0u64;
    for (i, &seed) in seeds.iter().enumerate() {
        if budget.is_some_and(|b| start.elapsed() > b) {
            break;
        }
        done += 1;
        let text = generate(seed);
        if print {
            println!("# case seed {seed:#x}\n{text}");
        }
        *current.lock().unwrap() = Some((Instant::now(), seed, text.clone()));
        let write = (i as u64)
            .is_multiple_of(write_every)
            .then(|| dir.join(format!("{seed:x}")));
        let clock = Instant::now();
        let result = run_case(&text, write.as_deref());
        let took = clock.elapsed();
        if took > slowest.0 {
            slowest = (took, seed);
        }
        if took > Duration::from_secs(2) && slow.len() < 20 {
            slow.push((seed, took.as_secs_f64()));
        }
        if let Some(w) = &write {
            let _ = std::fs::remove_dir_all(w);
        }
        match result {
            Ok(t) => {
                resolved += u64::from(t.resolved);
                fields += t.fields as u64;
                built += t.built as u64;
                robots += t.robots as u64;
                written += u64::from(write.is_some() && t.built > 0);
                for c in t.resolve_codes {
                    *resolve_codes.entry(c).or_default() += 1;
                }
                for c in t.build_codes {
                    *build_codes.entry(c).or_default() += 1;
                }
            }
            Err(f) => {
                let entry = failures.entry(f.signature.clone());
                match entry {
                    std::collections::btree_map::Entry::Occupied(mut o) => o.get_mut().0 += 1,
                    std::collections::btree_map::Entry::Vacant(v) => {
                        eprintln!(
                            "build fuzzer: case seed {seed:#x} FAILED: {}\n{}\n--- program ---\n{text}",
                            f.signature, f.detail
                        );
                        *current.lock().unwrap() = Some((Instant::now(), seed, text.clone()));
                        let small = minimise(&text, &f.signature, 400);
                        eprintln!("--- minimised ---\n{small}");
                        v.insert((1, seed, f.detail, small));
                    }
                }
            }
        }
        *current.lock().unwrap() = None;
        if last_report.elapsed() > Duration::from_secs(60) {
            last_report = Instant::now();
            eprintln!(
                "build fuzzer: {} cases in {:.0} s, {} failure kinds",
                i + 1,
                start.elapsed().as_secs_f64(),
                failures.len()
            );
        }
    }
    QUIET.store(false, Ordering::SeqCst);
    let _ = std::fs::remove_dir_all(&dir);
    let n = done;
    let secs = start.elapsed().as_secs_f64();
    let top = |m: &BTreeMap<&'static str, u64>| {
        let mut v: Vec<(&&str, &u64)> = m.iter().collect();
        v.sort_by(|a, b| b.1.cmp(a.1));
        v.iter()
            .take(12)
            .map(|(c, k)| format!("{c} {k}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    println!(
        "build fuzzer: seed {base:#x}, {n} cases in {secs:.1} s ({:.1} ms/case, slowest {:.0} ms: case seed {:#x})\n  resolved {resolved}/{n} ({:.1} %); fields built {built}/{fields} ({:.1} %); {robots} robots simulated (x4); {written} cases written to disk\n  resolve errors: {}\n  build errors: {}",
        secs * 1e3 / n.max(1) as f64,
        slowest.0.as_secs_f64() * 1e3,
        slowest.1,
        100.0 * resolved as f64 / n.max(1) as f64,
        100.0 * built as f64 / fields.max(1) as f64,
        top(&resolve_codes),
        top(&build_codes),
    );
    if !slow.is_empty() {
        let list: Vec<String> = slow
            .iter()
            .map(|(s, t)| format!("{s:#x} {t:.1} s"))
            .collect();
        println!(
            "  cases over 2 s (reported, not asserted): {}",
            list.join(", ")
        );
    }
    let strict = std::env::var("STMC_FUZZ_STRICT").is_ok();
    let mut new_failures = 0;
    for (sig, (count, seed, detail, small)) in &failures {
        let known = KNOWN
            .iter()
            .find(|(parts, _)| parts.iter().all(|p| sig.contains(p)));
        let label = match known {
            Some((_, test)) => format!("KNOWN (reproducer: {test})"),
            None => {
                new_failures += 1;
                "FAILURE".into()
            }
        };
        println!(
            "{label} x{count}: {sig}\n  first case seed {seed:#x}: {detail}\n--- minimised ---\n{small}"
        );
    }
    let failing = if strict { failures.len() } else { new_failures };
    assert!(
        failing == 0,
        "{failing} kinds of failure (see above; known ones fail only with STMC_FUZZ_STRICT)"
    );
    // The generator must mostly make programs that resolve and fields that build.
    if only.is_none() && n >= 100 {
        assert!(
            resolved * 10 >= n * 7,
            "only {resolved} of {n} programs resolve"
        );
        assert!(
            built * 10 >= fields * 3,
            "only {built} of {fields} fields build"
        );
    }
}

/// `stmc test -o DIR` on generated programs: exit 0, 1 or 2, never a signal; every
/// field's five files or none, the same bytes as the in-process build.
#[test]
fn stmc_test_binary_on_generated_programs() {
    let cases = env_u64("STMC_FUZZ_CLI_CASES", 4);
    let base = env_u64("STMC_FUZZ_SEED", 0x5eed) ^ 0xc11;
    let root = temp_dir("cli");
    std::fs::create_dir_all(&root).unwrap();
    for i in 0..cases {
        let seed = case_seed(base, i);
        let text = generate(seed);
        let prog = root.join(format!("p{i}.stm"));
        std::fs::write(&prog, &text).unwrap();
        let out = root.join(format!("out{i}"));
        let mut child = common::ChildGuard::spawn(
            common::stmc_command()
                .arg("test")
                .arg("-o")
                .arg(&out)
                .arg(&prog)
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::null()),
        );
        let clock = Instant::now();
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break s;
            }
            if clock.elapsed() > Duration::from_secs(120) {
                let _ = child.kill();
                panic!("stmc test hangs on case seed {seed:#x}:\n{text}");
            }
            std::thread::sleep(Duration::from_millis(10));
        };
        assert!(
            matches!(status.code(), Some(0..=2)),
            "stmc test exited with {status:?} on case seed {seed:#x}:\n{text}"
        );
        // The same program in process: which fields build, and their bytes.
        let mut sources = Sources::new();
        let resolved = resolve::resolve_bytes(
            &mut sources,
            "p.stm",
            None,
            text.as_bytes().to_vec(),
            &SearchPath::default(),
        );
        let mut expected: Vec<(PathBuf, Vec<u8>)> = Vec::new();
        if !resolved.has_errors() {
            for field in &resolved.program.fields {
                if let Ok(b) = build_field(&resolved.program, field, &|| {}) {
                    for (p, bytes) in b.paths(&out).into_iter().zip(b.encode(field)) {
                        expected.push((p, bytes));
                    }
                }
            }
        } else {
            assert_eq!(status.code(), Some(1), "resolve errors exit 1: {seed:#x}");
        }
        let mut found: Vec<PathBuf> = std::fs::read_dir(&out)
            .map(|d| d.flatten().map(|e| e.path()).collect())
            .unwrap_or_default();
        found.sort();
        let mut names: Vec<PathBuf> = expected.iter().map(|(p, _)| p.clone()).collect();
        names.sort();
        assert_eq!(
            found, names,
            "files written for case seed {seed:#x}:\n{text}"
        );
        for (p, bytes) in &expected {
            let on_disk = std::fs::read(p).unwrap();
            assert!(
                &on_disk == bytes,
                "{} differs from the in-process build (case seed {seed:#x}):\n{text}",
                p.display()
            );
        }
    }
    let _ = std::fs::remove_dir_all(&root);
}

// ---------------------------------------------------------------- reproducers
//
// Failures the fuzzer found, each kept as a test once fixed. A new one goes here as an
// `#[ignore]`d reproducer with an entry in `KNOWN` until it is fixed.

/// Resolve a program and build every field; a panic fails the test.
fn build_every_field(src: &str) {
    let program = common::compile(src);
    for field in &program.fields {
        let _ = build_field(&program, field, &|| {});
    }
}

/// An index that is NaN where the robot runs (`(-phi)^0.7` above the x axis) with a
/// `min turn radius`: the speed is NaN, so `w.clamp(-wmax, wmax)` in
/// `stmc::verify::robot::Model::rhs` (src/verify/robot.rs) panics with "min > max, or
/// either was NaN". `stmc build` aborts with exit code 101.
#[test]
fn fixed_min_turn_radius_with_nan_intensity_does_not_panic() {
    build_every_field(
        "metric bad = index (-phi)^0.7
field f {
  frame 40 x 40 px
  robot min turn radius 40 um
  bad at (0, 0)
  verify {
    robot at (20, 50) um for 10 s
  }
}
",
    );
}

/// A polygon whose coordinates are near the largest doubles (here about 4.5e302 µm; a
/// wild `pixel 1e298 mm` puts them there): products of coordinates overflow, a
/// vertex's turning angle is NaN, and `sc::quadrature::gauss_jacobi`
/// (crates/sc/src/quadrature.rs:42) fails `assert!(n >= 1 && a > -1.0 && b > -1.0)`
/// inside `sc::disk::solve_disk`. `stmc check` aborts with exit code 101. Either
/// `sc::polygon::validate_polygon` should work on centred, normalised vertices (or
/// reject non-finite angles as `PolygonError::NonFinite`), or the resolver should reject
/// coordinates whose products overflow.
#[test]
fn fixed_polygon_near_f64_max_is_refused_not_a_panic() {
    build_every_field(
        "field f0 {
  region g0 {
    boundary polygon (1.6970619009687804e302, 8.96560970236235e301) (4.5054862789663004e302, -1.5652590255425198e302) (2.1418432222907612e302, -4.261683943950213e302) (-4.5054862789663004e302, 1.5652590255425198e302) (-3.506872808700258e302, 2.704469211055978e302) (3.32032314559284e301, -6.6065376265800065e301) um
  }
}
",
    );
}
