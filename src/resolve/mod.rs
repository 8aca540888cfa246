//! Stage 2, resolve: load `use`d modules, bind names in scopes, check units and
//! arities, turn behaviours into metrics. Resolution goes on after an error so
//! that one run reports as many problems as it can.

mod behaviour;
mod expr;
mod field;
mod law;
pub mod modules;
pub mod program;
mod suggest;
pub mod time;
pub mod volume;

use std::collections::HashMap;
use std::path::Path;

use crate::diagnostic::{Code, Diagnostic};
use crate::parse::ast::{self, Item, UseTarget};
use crate::source::{FileId, Sources, Span};
use crate::units::Dim;
use expr::{Env, Lowering, TimeScope, Want};
pub use field::met_at_start;
pub use modules::SearchPath;
use program::{Footprint, Metric, Program};

/// The result of compiling one root file: the program (complete only when there are
/// no errors) and every diagnostic found.
pub struct Output {
    pub program: Program,
    pub diagnostics: Vec<Diagnostic>,
}

impl Output {
    pub fn has_errors(&self) -> bool {
        self.diagnostics.iter().any(Diagnostic::is_error)
    }
}

/// Read a root file from disk and resolve it. `Err` only when the file cannot be read.
pub fn resolve_path(
    sources: &mut Sources,
    path: &Path,
    search: &SearchPath,
) -> Result<Output, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let name = path.display().to_string();
    let dir = path.parent().map(|d| {
        if d.as_os_str().is_empty() {
            Path::new(".")
        } else {
            d
        }
    });
    Ok(resolve_bytes(sources, &name, dir, bytes, search))
}

/// Resolve a root file given as bytes (non-UTF-8 is a diagnostic, not a failure).
pub fn resolve_bytes(
    sources: &mut Sources,
    name: &str,
    dir: Option<&Path>,
    bytes: Vec<u8>,
    search: &SearchPath,
) -> Output {
    match String::from_utf8(bytes) {
        Ok(text) => {
            let file = sources.add(name, dir, text);
            resolve_file(sources, file, search)
        }
        Err(e) => {
            let at = e.utf8_error().valid_up_to();
            let bad = e.utf8_error().error_len().unwrap_or(1);
            let text = String::from_utf8_lossy(e.as_bytes()).into_owned();
            let file = sources.add(name, dir, text);
            let d = Diagnostic::error(Code::Encoding, "the file is not valid UTF-8")
                .label(
                    Span::new(file, at, at + 3.min(bad.max(1) * 3)),
                    format!("invalid byte{} here", if bad == 1 { "" } else { "s" }),
                )
                .help("save the program as UTF-8 text");
            Output {
                program: Program::default(),
                diagnostics: vec![d],
            }
        }
    }
}

/// Resolve a root file already in `sources`.
pub fn resolve_file(sources: &mut Sources, root: FileId, search: &SearchPath) -> Output {
    let mut r = Resolver {
        sources,
        search,
        modules: Vec::new(),
        keys: HashMap::new(),
        diags: Vec::new(),
        program: Program::default(),
        behaviours: Vec::new(),
        broken_metrics: Default::default(),
    };
    let mut stack = Vec::new();
    let root_idx = r.load(root, "<root>".to_string(), &mut stack);
    let order = r.dependency_order(root_idx);
    for m in order {
        r.resolve_module(m, m == root_idx);
    }
    if r.modules[root_idx].ast.items.is_empty() && r.diags.is_empty() {
        let len = r.sources.text(root).len();
        r.diags.push(
            Diagnostic::error(Code::Empty, "the program is empty")
                .label(Span::new(root, 0, len), "nothing defined here")
                .help("a program defines at least one `field`; see examples/rally.stm"),
        );
    }
    Output {
        program: r.program,
        diagnostics: r.diags,
    }
}

/// A definition visible in a module's scope.
#[derive(Clone, Debug)]
enum Def {
    Metric(usize),
    Behaviours(Vec<usize>),
    Let(f64, Dim),
}

struct Module {
    file: FileId,
    ast: ast::Module,
    /// Modules this one uses, with the span of the `use`.
    uses: Vec<(usize, Span)>,
    /// Its own definitions, with the span of each name.
    own: HashMap<String, (Def, Span)>,
    /// Own plus imported.
    scope: HashMap<String, (Def, Span)>,
}

pub(crate) struct Behaviour {
    pub def: ast::BehaviourDef,
    pub slots: Vec<(String, Dim, Want)>,
    pub metric: usize,
    pub args: Vec<program::Code>,
}

struct Resolver<'s> {
    sources: &'s mut Sources,
    search: &'s SearchPath,
    modules: Vec<Module>,
    keys: HashMap<String, usize>,
    diags: Vec<Diagnostic>,
    program: Program,
    behaviours: Vec<Behaviour>,
    /// Metrics whose definition failed (already reported): a use of one is not
    /// reported again as unknown.
    broken_metrics: std::collections::HashSet<String>,
}

impl Resolver<'_> {
    /// Parse a file and, depth first, everything it uses.
    fn load(&mut self, file: FileId, key: String, stack: &mut Vec<(String, usize)>) -> usize {
        let (module, diags) = crate::parse::parse(file, self.sources.text(file));
        self.diags.extend(diags);
        let idx = self.modules.len();
        self.keys.insert(key.clone(), idx);
        let uses: Vec<ast::Use> = module
            .items
            .iter()
            .filter_map(|i| match i {
                Item::Use(u) => Some(u.clone()),
                _ => None,
            })
            .collect();
        self.modules.push(Module {
            file,
            ast: module,
            uses: Vec::new(),
            own: HashMap::new(),
            scope: HashMap::new(),
        });
        stack.push((key, idx));
        let dir = self.sources.get(file).dir.clone();
        for u in uses {
            let found = match &u.target {
                UseTarget::Module(name) => {
                    modules::find_module(&name.name, dir.as_deref(), self.search).map_err(|tried| {
                        let mut d = Diagnostic::error(
                            Code::UnknownModule,
                            format!("cannot find module `{}`", name.name),
                        )
                        .label(name.span, "no such module");
                        let bundled: Vec<&str> = modules::BUNDLED.iter().map(|(n, _)| *n).collect();
                        d = match suggest::did_you_mean(&name.name, bundled.iter().copied()) {
                            Some(h) => d.help(h),
                            None => d.help(format!(
                                "looked in the bundled library ({}){}{}",
                                bundled.join(", "),
                                if tried.is_empty() { "" } else { " and in " },
                                tried.join(", ")
                            )),
                        };
                        d
                    })
                }
                UseTarget::Path { path, span } => {
                    modules::find_path(path, dir.as_deref()).map_err(|p| {
                        Diagnostic::error(Code::UnknownPath, format!("cannot find `{path}`"))
                            .label(*span, format!("no file at {p}"))
                            .help("paths are relative to the file that uses them")
                    })
                }
            };
            let found = match found {
                Ok(f) => f,
                Err(d) => {
                    self.diags.push(d);
                    continue;
                }
            };
            if let Some(pos) = stack.iter().position(|(k, _)| *k == found.key) {
                let chain: Vec<String> = stack[pos..]
                    .iter()
                    .map(|&(_, m)| self.sources.get(self.modules[m].file).name.clone())
                    .chain(std::iter::once(found.name.clone()))
                    .collect();
                self.diags.push(
                    Diagnostic::error(Code::UseCycle, "modules use each other in a cycle")
                        .label(u.span, "this `use` closes the cycle")
                        .help(format!("the cycle: {}", chain.join(" → "))),
                );
                continue;
            }
            let target = match self.keys.get(&found.key) {
                Some(&m) => m,
                None => match found.text {
                    Ok(text) => {
                        let f = self.sources.add(found.name, found.dir.as_deref(), text);
                        self.load(f, found.key, stack)
                    }
                    Err(e) => {
                        self.diags.push(
                            Diagnostic::error(Code::Io, format!("cannot read `{}`", found.name))
                                .label(u.span, e),
                        );
                        continue;
                    }
                },
            };
            self.modules[idx].uses.push((target, u.span));
        }
        stack.pop();
        idx
    }

    /// Modules in an order where every module comes after those it uses.
    fn dependency_order(&self, root: usize) -> Vec<usize> {
        fn visit(r: &Resolver, m: usize, seen: &mut Vec<bool>, out: &mut Vec<usize>) {
            if seen[m] {
                return;
            }
            seen[m] = true;
            for &(u, _) in &r.modules[m].uses {
                visit(r, u, seen, out);
            }
            out.push(m);
        }
        let mut seen = vec![false; self.modules.len()];
        let mut out = Vec::new();
        visit(self, root, &mut seen, &mut out);
        out
    }

    fn resolve_module(&mut self, m: usize, is_root: bool) {
        // Imports first, so own definitions can be checked against them.
        let mut scope: HashMap<String, (Def, Span)> = HashMap::new();
        let uses = self.modules[m].uses.clone();
        for (u, use_span) in uses {
            let own = self.modules[u].own.clone();
            let mut names: Vec<_> = own.into_iter().collect();
            names.sort_by(|a, b| a.0.cmp(&b.0));
            for (name, (def, span)) in names {
                if let Some((_, prev)) = scope.get(&name) {
                    if *prev != span {
                        self.diags.push(
                            Diagnostic::error(
                                Code::DuplicateImport,
                                format!("two used modules both define `{name}`"),
                            )
                            .label(use_span, format!("this `use` brings a second `{name}`"))
                            .secondary(span, "defined here")
                            .secondary(*prev, "and here"),
                        );
                    }
                    continue;
                }
                scope.insert(name, (def, span));
            }
        }
        self.modules[m].scope = scope;
        let items = std::mem::take(&mut self.modules[m].ast.items);
        for item in &items {
            match item {
                Item::Let(l) => self.resolve_let(m, l),
                Item::Metric(d) => self.resolve_metric(m, d),
                Item::Behaviour(b) => self.resolve_behaviour(m, b),
                Item::Use(_) | Item::Field(_) | Item::Volume(_) | Item::Law(_) => {}
            }
        }
        // Laws after every metric, so a law may come before the metric it is about.
        for item in &items {
            if let Item::Law(l) = item {
                self.resolve_law(m, l);
            }
        }
        for item in &items {
            if let Item::Field(f) | Item::Volume(f) = item {
                if is_root {
                    if matches!(item, Item::Volume(_)) {
                        self.resolve_volume(m, f);
                    } else {
                        self.resolve_field(m, f);
                    }
                } else {
                    self.diags.push(
                        Diagnostic::error(Code::FieldInModule, "a used module cannot define fields")
                            .label(f.name.span, "field in a module")
                            .help("move the field into the program that is compiled, or `use` only metrics and behaviours"),
                    );
                }
            }
        }
        self.modules[m].ast.items = items;
    }

    /// Record a definition in module `m`, reporting clashes with both places.
    fn define(&mut self, m: usize, name: &ast::Ident, def: Def) -> bool {
        let module = &self.modules[m];
        if let Some((old, prev)) = module.scope.get(&name.name) {
            let both_behaviours = matches!((old, &def), (Def::Behaviours(_), Def::Behaviours(_)));
            if !both_behaviours {
                let here = module.own.contains_key(&name.name);
                self.diags.push(
                    Diagnostic::error(
                        Code::DuplicateDefinition,
                        format!("`{}` is defined twice", name.name),
                    )
                    .label(name.span, "second definition")
                    .secondary(
                        *prev,
                        if here {
                            "first defined here"
                        } else {
                            "defined in a used module"
                        },
                    )
                    .help("rename one of them"),
                );
                return false;
            }
        }
        let module = &mut self.modules[m];
        let def = match (module.scope.get(&name.name), def) {
            (Some((Def::Behaviours(old), _)), Def::Behaviours(new)) => {
                Def::Behaviours(old.iter().chain(new.iter()).copied().collect())
            }
            (_, d) => d,
        };
        let span = module.scope.get(&name.name).map_or(name.span, |(_, s)| *s);
        module.scope.insert(name.name.clone(), (def.clone(), span));
        let own = match (module.own.get(&name.name), def) {
            (Some((Def::Behaviours(old), _)), Def::Behaviours(new)) => Def::Behaviours(
                old.iter()
                    .chain(new.iter().filter(|b| !old.contains(b)))
                    .copied()
                    .collect(),
            ),
            (_, d) => d,
        };
        module.own.insert(name.name.clone(), (own, span));
        true
    }

    fn lets(&self, m: usize) -> HashMap<String, (f64, Dim)> {
        self.modules[m]
            .scope
            .iter()
            .filter_map(|(n, (d, _))| match d {
                Def::Let(v, dim) => Some((n.clone(), (*v, *dim))),
                _ => None,
            })
            .collect()
    }

    fn resolve_let(&mut self, m: usize, l: &ast::Let) {
        let lets = self.lets(m);
        let env = Env {
            lets: &lets,
            locals: false,
            params: &[],
            pixel_um: None,
            time: TimeScope::None,
        };
        let mut low = Lowering {
            diags: &mut self.diags,
        };
        let Some((code, ty)) = low.lower(&env, &l.value) else {
            return;
        };
        let value = match code {
            program::Code::Const(v) if v.is_finite() && !ty.boolean => v,
            _ => {
                self.diags.push(
                    Diagnostic::error(
                        Code::LetNotFinite,
                        format!("`{}` is not a finite number", l.name.name),
                    )
                    .label(l.value.span, "this value"),
                );
                return;
            }
        };
        if l.name.name == "t" {
            self.diags.push(time_reserved(&l.name, "a `let`"));
            return;
        }
        self.define(m, &l.name, Def::Let(value, ty.dim));
    }

    fn resolve_metric(&mut self, m: usize, d: &ast::MetricDef) {
        let mut params = Vec::new();
        let mut ok = true;
        for p in &d.params {
            if let Some((_, prev)) = params
                .iter()
                .find(|(n, _): &&(String, Span)| *n == p.name.name)
            {
                self.diags.push(
                    Diagnostic::error(
                        Code::DuplicateParameter,
                        format!("parameter `{}` is declared twice", p.name.name),
                    )
                    .label(p.name.span, "second")
                    .secondary(*prev, "first"),
                );
                ok = false;
            }
            params.push((p.name.name.clone(), p.name.span));
        }
        for p in d.params.iter().filter(|p| p.name.name == "t") {
            self.diags
                .push(time_reserved(&p.name, "a metric parameter"));
            ok = false;
        }
        // The body reads a coordinate before a parameter: such a parameter would
        // never be read, and its argument silently ignored.
        for p in d
            .params
            .iter()
            .filter(|p| expr::is_coordinate(&p.name.name))
        {
            self.diags.push(
                Diagnostic::error(
                    Code::ParamIsCoordinate,
                    format!("a metric parameter cannot be named `{}`", p.name.name),
                )
                .label(p.name.span, "a lens coordinate")
                .help(format!(
                    "inside a metric body `{}` is the lens coordinate (r, x, y, phi, z are in units of the radius): choose another name",
                    p.name.name
                )),
            );
            ok = false;
        }
        let mut typed = Vec::new();
        for p in &d.params {
            let dim = match &p.ty {
                None => Dim::NONE,
                Some(t) => match t.name.as_str() {
                    "number" => Dim::NONE,
                    "angle" => Dim::ANGLE,
                    // A period or a switching time of a metric body that reads `t`.
                    "time" => Dim::TIME,
                    other => {
                        let mut diag = Diagnostic::error(
                            Code::ParamType,
                            format!(
                                "metric parameters are numbers, angles or times, not `{other}`"
                            ),
                        )
                        .label(t.span, "unknown parameter type");
                        diag = match suggest::did_you_mean(other, ["number", "angle", "time"]) {
                            Some(h) => diag.help(h),
                            None => diag.help("lens coordinates are in units of the radius, so lengths are plain numbers"),
                        };
                        self.diags.push(diag);
                        ok = false;
                        Dim::NONE
                    }
                },
            };
            typed.push((p.name.name.clone(), dim));
        }
        let lets = self.lets(m);
        let env = Env {
            lets: &lets,
            locals: true,
            params: &typed,
            pixel_um: None,
            time: TimeScope::None,
        };
        let mut low = Lowering {
            diags: &mut self.diags,
        };
        let body = low.lower(&env, &d.body);
        if let Some((_, ty)) = &body
            && (ty.boolean || !ty.dim.is_dimensionless())
        {
            let what = if ty.boolean {
                "a comparison".to_string()
            } else {
                ty.dim.describe()
            };
            low.diags.push(
                Diagnostic::error(
                    Code::MetricNotPlain,
                    format!(
                        "a metric's {} must be a plain number, found {what}",
                        kind_word(d.kind)
                    ),
                )
                .label(d.body.span, what)
                .help(
                    "lens coordinates r, x, y are in units of the radius: no units inside a metric",
                ),
            );
            ok = false;
        }
        let footprint = match &d.footprint {
            None => Some(Footprint::Whole),
            Some(f) => footprint(&mut low, &env, f),
        };
        let (Some((body, _)), Some(footprint), true) = (body, footprint, ok) else {
            self.broken_metrics.insert(d.name.name.clone());
            return;
        };
        let idx = self.program.metrics.len();
        self.program.metrics.push(Metric {
            name: d.name.name.clone(),
            params: typed,
            kind: d.kind,
            body,
            footprint,
            laws: Vec::new(),
            span: d.name.span,
        });
        self.define(m, &d.name, Def::Metric(idx));
    }

    fn metric_in_scope(&mut self, m: usize, name: &ast::Ident) -> Option<usize> {
        match self.modules[m].scope.get(&name.name) {
            Some((Def::Metric(i), _)) => Some(*i),
            Some((_, span)) => {
                let span = *span;
                self.diags.push(
                    Diagnostic::error(Code::NotAMetric, format!("`{}` is not a metric", name.name))
                        .label(name.span, "a metric is needed here")
                        .secondary(span, "defined here"),
                );
                None
            }
            None if self.broken_metrics.contains(&name.name) => None,
            None => {
                let names: Vec<String> = self.modules[m]
                    .scope
                    .iter()
                    .filter(|(_, (d, _))| matches!(d, Def::Metric(_)))
                    .map(|(n, _)| n.clone())
                    .collect();
                let mut d = Diagnostic::error(
                    Code::UnknownMetric,
                    format!("unknown metric `{}`", name.name),
                )
                .label(name.span, "not defined");
                d = match suggest::did_you_mean(&name.name, names.iter().map(String::as_str)) {
                    Some(h) => d.help(h),
                    None if names.is_empty() => {
                        d.help("no metrics are defined: did you forget `use lenses`?")
                    }
                    None => d.help("define it with `metric NAME = index EXPR`"),
                };
                self.diags.push(d);
                None
            }
        }
    }

    fn resolve_behaviour(&mut self, m: usize, b: &ast::BehaviourDef) {
        let mut slots = Vec::new();
        let mut ok = true;
        for item in &b.pattern {
            if let ast::PatternItem::Slot { name, ty } = item {
                match Want::from_type_name(&ty.name) {
                    Some(w) => slots.push((name.name.clone(), w.dim(), w)),
                    None => {
                        let mut d = Diagnostic::error(
                            Code::SlotType,
                            format!("unknown slot type `{}`", ty.name),
                        )
                        .label(ty.span, "not a type");
                        d = match suggest::did_you_mean(&ty.name, Want::TYPE_NAMES) {
                            Some(h) => d.help(h),
                            None => {
                                d.help(format!("the types are {}", Want::TYPE_NAMES.join(", ")))
                            }
                        };
                        self.diags.push(d);
                        ok = false;
                    }
                }
            }
        }
        let Some(metric) = self.metric_in_scope(m, &b.target) else {
            return;
        };
        if !ok {
            return;
        }
        let params: Vec<(String, Dim)> = slots.iter().map(|(n, d, _)| (n.clone(), *d)).collect();
        let lets = self.lets(m);
        let env = Env {
            lets: &lets,
            locals: false,
            params: &params,
            pixel_um: None,
            time: TimeScope::None,
        };
        let want_params = self.program.metrics[metric].params.clone();
        if want_params.len() != b.args.len() {
            self.diags.push(arity_error(
                &self.program.metrics[metric],
                b.args.len(),
                b.target.span,
            ));
            return;
        }
        let mut low = Lowering {
            diags: &mut self.diags,
        };
        let mut args = Vec::new();
        for (a, (pname, pdim)) in b.args.iter().zip(&want_params) {
            let Some((code, ty)) = low.lower(&env, a) else {
                ok = false;
                continue;
            };
            let want = behaviour::want_of(*pdim);
            // Parameters are only known at placement; check the kind with a nonzero probe.
            if low
                .check_kind(1.0, ty, a, want, &format!("parameter `{pname}`"))
                .is_none()
            {
                ok = false;
            }
            args.push(code);
        }
        if !ok {
            return;
        }
        let idx = self.behaviours.len();
        // Two behaviours with the same words and slots cannot be told apart.
        let shape = pattern_shape(&b.pattern);
        if let Some((Def::Behaviours(existing), _)) = self.modules[m].scope.get(&b.name.name)
            && let Some(&other) = existing
                .iter()
                .find(|&&o| pattern_shape(&self.behaviours[o].def.pattern) == shape)
        {
            let prev = self.behaviours[other].def.name.span;
            self.diags.push(
                Diagnostic::error(
                    Code::DuplicateBehaviourForm,
                    format!(
                        "behaviour `{}` is defined twice with the same words",
                        b.name.name
                    ),
                )
                .label(b.name.span, "second definition")
                .secondary(prev, "first defined here"),
            );
            return;
        }
        self.behaviours.push(Behaviour {
            def: b.clone(),
            slots,
            metric,
            args,
        });
        self.define(m, &b.name, Def::Behaviours(vec![idx]));
    }
}

/// `t` is the time wherever a field or a metric body reads it: nothing else may
/// take the name (it would be hidden, or hide the time).
fn time_reserved(name: &ast::Ident, what: &str) -> Diagnostic {
    Diagnostic::error(Code::TimeReserved, format!("{what} cannot be named `t`"))
        .label(name.span, "`t` is the time")
        .help("`t` is the time since a field started, in fields and metric bodies: choose another name")
}

fn kind_word(k: crate::ir::MetricKind) -> &'static str {
    match k {
        crate::ir::MetricKind::Index => "index",
        crate::ir::MetricKind::Intensity => "intensity",
    }
}

fn pattern_shape(p: &[ast::PatternItem]) -> Vec<Option<String>> {
    p.iter()
        .map(|i| match i {
            ast::PatternItem::Word(w) => Some(w.name.clone()),
            ast::PatternItem::Slot { .. } => None,
        })
        .collect()
}

pub(crate) fn arity_error(metric: &Metric, given: usize, span: Span) -> Diagnostic {
    let n = metric.params.len();
    let names: Vec<&str> = metric.params.iter().map(|(n, _)| n.as_str()).collect();
    Diagnostic::error(
        Code::MetricArity,
        format!(
            "metric `{}` takes {n} argument{}, but {given} {} given",
            metric.name,
            if n == 1 { "" } else { "s" },
            if given == 1 { "was" } else { "were" }
        ),
    )
    .label(span, format!("{given} given here"))
    .secondary(
        metric.span,
        format!("`{}({})` defined here", metric.name, names.join(", ")),
    )
}

/// `within r < C` is a disk, `within abs(y) < C` a channel; nothing else is a footprint.
fn footprint(low: &mut Lowering, env: &Env, f: &ast::Expr) -> Option<Footprint> {
    use crate::ir::BinOp;
    use ast::ExprKind;
    let bad = |low: &mut Lowering| {
        low.diags.push(
            Diagnostic::error(Code::Footprint, "a footprint is `r < R` or `abs(y) < H`")
                .label(f.span, "not a footprint")
                .help(
                    "write `within r < 1` for a disk lens, or `within abs(y) < 0.5` for a channel",
                ),
        );
        None
    };
    let ExprKind::Binary {
        op: BinOp::Lt | BinOp::Le,
        lhs,
        rhs,
    } = &f.kind
    else {
        return bad(low);
    };
    let no_params = Env {
        lets: env.lets,
        locals: false,
        params: &[],
        pixel_um: None,
        time: TimeScope::None,
    };
    let shape = match &lhs.kind {
        ExprKind::Var(v) if v.name == "r" => Footprint::Disk(0.0),
        ExprKind::Call { name, args }
            if name.name == "abs"
                && args.len() == 1
                && matches!(&args[0].kind, ExprKind::Var(v) if v.name == "y") =>
        {
            Footprint::Band(0.0)
        }
        _ => return bad(low),
    };
    let c = low.constant(&no_params, rhs, Want::Number, "the footprint size")?;
    if c <= 0.0 {
        low.diags.push(
            Diagnostic::error(
                Code::FootprintNotPositive,
                "a footprint must have a positive size",
            )
            .label(rhs.span, format!("{c}"))
            .help("in units of the lens radius: `within r < 1` is the lens disk"),
        );
        return None;
    }
    Some(match shape {
        Footprint::Disk(_) => Footprint::Disk(c),
        _ => Footprint::Band(c),
    })
}
