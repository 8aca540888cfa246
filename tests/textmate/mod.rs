//! A small TextMate grammar engine, enough to tokenise `.stm` files with
//! `editors/vscode/syntaxes/stm.tmLanguage.json` as VS Code would: `match` rules,
//! `begin`/`end` rules (with `contentName`), `patterns`, `include` (`#name`, `$self`,
//! `$base`), a `repository`, and `captures` / `beginCaptures` / `endCaptures` by
//! group number. Regexes run on fancy-regex, which agrees with Oniguruma on the subset
//! the grammar keeps to (editors/README.md); anything else is refused when loading.
//! Lines are matched one at a time, without their line end, as in VS Code.
#![allow(dead_code)]

use std::collections::HashMap;

use fancy_regex::{Captures, Regex};
use serde_json::{Map, Value};

/// One piece of a line with the scopes that apply to it, outermost first.
#[derive(Clone, Debug)]
pub struct Token {
    /// 1-based line number.
    pub line: usize,
    /// Byte offset in the line.
    pub col: usize,
    pub text: String,
    pub scopes: Vec<String>,
}

impl Token {
    /// The innermost scope.
    pub fn scope(&self) -> &str {
        self.scopes.last().map_or("", String::as_str)
    }
}

type Captured = Vec<(usize, String)>;

enum Rule {
    Match {
        re: Regex,
        name: Option<String>,
        captures: Captured,
    },
    BeginEnd {
        begin: Regex,
        end: String,
        name: Option<String>,
        content_name: Option<String>,
        begin_captures: Captured,
        end_captures: Captured,
        patterns: Vec<usize>,
    },
    Group(Vec<usize>),
    Include(String),
}

pub struct Grammar {
    scope_name: String,
    rules: Vec<Rule>,
    root: Vec<usize>,
    repository: HashMap<String, usize>,
}

const KEYS: [&str; 11] = [
    "match",
    "name",
    "captures",
    "begin",
    "end",
    "beginCaptures",
    "endCaptures",
    "contentName",
    "patterns",
    "include",
    "comment",
];

/// Constructs whose meaning differs between Oniguruma and fancy-regex (or that
/// fancy-regex lacks): refused so that the tested grammar is the one VS Code runs.
const REFUSED: [&str; 6] = ["\\G", "\\h", "\\H", "(?>", "\\p{", "\\k<"];

impl Grammar {
    pub fn load(json: &str) -> Result<Grammar, String> {
        let v: Value = serde_json::from_str(json).map_err(|e| e.to_string())?;
        let obj = v.as_object().ok_or("grammar is not an object")?;
        let scope_name = obj
            .get("scopeName")
            .and_then(Value::as_str)
            .ok_or("no scopeName")?
            .to_string();
        let mut g = Grammar {
            scope_name,
            rules: Vec::new(),
            root: Vec::new(),
            repository: HashMap::new(),
        };
        if let Some(repo) = obj.get("repository") {
            let repo = repo.as_object().ok_or("repository is not an object")?;
            for (name, rule) in repo {
                let id = g
                    .compile(rule)
                    .map_err(|e| format!("repository.{name}: {e}"))?;
                g.repository.insert(name.clone(), id);
            }
        }
        let patterns = obj.get("patterns").ok_or("no top-level patterns")?;
        g.root = g.compile_list(patterns)?;
        // Every include must name a rule.
        for r in &g.rules {
            if let Rule::Include(n) = r
                && n != "$self"
                && !g.repository.contains_key(n)
            {
                return Err(format!("include #{n}: no such repository rule"));
            }
        }
        Ok(g)
    }

    fn compile_list(&mut self, v: &Value) -> Result<Vec<usize>, String> {
        v.as_array()
            .ok_or("patterns is not a list")?
            .iter()
            .map(|p| self.compile(p))
            .collect()
    }

    fn compile(&mut self, v: &Value) -> Result<usize, String> {
        let o = v.as_object().ok_or("rule is not an object")?;
        if let Some(k) = o.keys().find(|k| !KEYS.contains(&k.as_str())) {
            return Err(format!("unsupported key `{k}`"));
        }
        let name = o.get("name").and_then(Value::as_str).map(str::to_string);
        let rule = if let Some(inc) = o.get("include") {
            match inc.as_str().ok_or("include is not a string")? {
                "$self" | "$base" => Rule::Group(self.root_placeholder()),
                s => match s.strip_prefix('#') {
                    Some(n) => Rule::Include(n.to_string()),
                    None => return Err(format!("include `{s}`: only #name, $self, $base")),
                },
            }
        } else if let Some(m) = o.get("match") {
            Rule::Match {
                re: regex(m)?,
                name,
                captures: captures(o.get("captures"))?,
            }
        } else if let Some(b) = o.get("begin") {
            let end = o
                .get("end")
                .and_then(Value::as_str)
                .ok_or("begin without end")?;
            regex(&Value::from(end))?;
            let all = captures(o.get("captures"))?;
            let pick = |k: &str| -> Result<Captured, String> {
                match o.get(k) {
                    Some(_) => captures(o.get(k)),
                    None => Ok(all.clone()),
                }
            };
            let (begin_captures, end_captures) = (pick("beginCaptures")?, pick("endCaptures")?);
            let patterns = match o.get("patterns") {
                Some(p) => self.compile_list(p)?,
                None => Vec::new(),
            };
            Rule::BeginEnd {
                begin: regex(b)?,
                end: end.to_string(),
                name,
                content_name: o
                    .get("contentName")
                    .and_then(Value::as_str)
                    .map(str::to_string),
                begin_captures,
                end_captures,
                patterns,
            }
        } else if let Some(p) = o.get("patterns") {
            Rule::Group(self.compile_list(p)?)
        } else {
            return Err("rule has no match, begin, patterns or include".into());
        };
        self.rules.push(rule);
        Ok(self.rules.len() - 1)
    }

    /// `$self` is the top-level list; it is compiled last, so point at a rule that
    /// stands for it.
    fn root_placeholder(&mut self) -> Vec<usize> {
        self.rules.push(Rule::Include("$self".into()));
        vec![self.rules.len() - 1]
    }

    /// The match and begin rules of a pattern list, includes followed, in order.
    fn leaves(&self, ids: &[usize], out: &mut Vec<usize>, depth: usize) {
        assert!(depth < 64, "include cycle in the grammar");
        for &id in ids {
            match &self.rules[id] {
                Rule::Match { .. } | Rule::BeginEnd { .. } => out.push(id),
                Rule::Group(ids) => self.leaves(ids, out, depth + 1),
                Rule::Include(n) if n == "$self" => self.leaves(&self.root, out, depth + 1),
                Rule::Include(n) => self.leaves(&[self.repository[n]], out, depth + 1),
            }
        }
    }

    /// Tokenise a whole text, line by line, carrying open begin/end rules across lines.
    pub fn tokenize(&self, text: &str) -> Vec<Token> {
        let mut stack: Vec<Frame> = Vec::new();
        let mut out = Vec::new();
        for (i, line) in text.lines().enumerate() {
            self.tokenize_line(i + 1, line, &mut stack, &mut out);
        }
        out
    }

    fn tokenize_line(
        &self,
        line_no: usize,
        line: &str,
        stack: &mut Vec<Frame>,
        out: &mut Vec<Token>,
    ) {
        let mut pos = 0;
        let mut stalls = 0;
        loop {
            let base = self.scopes(stack);
            let patterns = match stack.last() {
                Some(f) => match &self.rules[f.rule] {
                    Rule::BeginEnd { patterns, .. } => patterns.as_slice(),
                    _ => unreachable!(),
                },
                None => self.root.as_slice(),
            };
            let mut leaves = Vec::new();
            self.leaves(patterns, &mut leaves, 0);
            // The earliest match wins; on a tie the end of the open rule, then the
            // first pattern in order.
            let mut best: Option<(usize, Option<usize>, Captures)> = None;
            if let Some(f) = stack.last()
                && let Some(c) = f.end.captures_from_pos(line, pos).expect("regex runs")
            {
                best = Some((c.get(0).unwrap().start(), None, c));
            }
            for id in leaves {
                let re = match &self.rules[id] {
                    Rule::Match { re, .. } => re,
                    Rule::BeginEnd { begin, .. } => begin,
                    _ => unreachable!(),
                };
                let Some(c) = re.captures_from_pos(line, pos).expect("regex runs") else {
                    continue;
                };
                let m = c.get(0).unwrap();
                if m.start() == m.end() && matches!(self.rules[id], Rule::Match { .. }) {
                    continue; // an empty match scopes nothing
                }
                if best.as_ref().is_none_or(|(s, _, _)| m.start() < *s) {
                    best = Some((m.start(), Some(id), c));
                }
            }
            let Some((start, which, caps)) = best else {
                push(out, line_no, line, pos, line.len(), &base);
                return;
            };
            push(out, line_no, line, pos, start, &base);
            let end = caps.get(0).unwrap().end();
            match which.map(|id| (id, &self.rules[id])) {
                None => {
                    let f = stack.pop().unwrap();
                    let Rule::BeginEnd {
                        name, end_captures, ..
                    } = &self.rules[f.rule]
                    else {
                        unreachable!()
                    };
                    let mut scopes = self.scopes(stack);
                    scopes.extend(name.clone());
                    emit(out, line_no, line, &caps, &scopes, end_captures);
                }
                Some((_, Rule::Match { name, captures, .. })) => {
                    let mut scopes = base.clone();
                    scopes.extend(name.clone());
                    emit(out, line_no, line, &caps, &scopes, captures);
                }
                Some((
                    id,
                    Rule::BeginEnd {
                        name,
                        end: end_src,
                        begin_captures,
                        ..
                    },
                )) => {
                    let mut scopes = base.clone();
                    scopes.extend(name.clone());
                    emit(out, line_no, line, &caps, &scopes, begin_captures);
                    let end_re = Regex::new(end_src).expect("checked when loading");
                    stack.push(Frame {
                        rule: id,
                        end: end_re,
                    });
                }
                Some(_) => unreachable!(),
            }
            if end == pos {
                stalls += 1;
                assert!(
                    stalls < 16,
                    "grammar makes no progress on line {line_no}: {line}"
                );
            } else {
                stalls = 0;
            }
            pos = end;
        }
    }

    fn scopes(&self, stack: &[Frame]) -> Vec<String> {
        let mut s = vec![self.scope_name.clone()];
        for f in stack {
            if let Rule::BeginEnd {
                name, content_name, ..
            } = &self.rules[f.rule]
            {
                s.extend(name.clone());
                s.extend(content_name.clone());
            }
        }
        s
    }

    pub fn scope_name(&self) -> &str {
        &self.scope_name
    }

    /// Every regex source in the grammar (for checks on the subset it keeps to).
    pub fn regexes(json: &str) -> Vec<String> {
        fn walk(v: &Value, out: &mut Vec<String>) {
            match v {
                Value::Object(o) => {
                    for (k, v) in o {
                        if matches!(k.as_str(), "match" | "begin" | "end") {
                            out.extend(v.as_str().map(str::to_string));
                        } else {
                            walk(v, out);
                        }
                    }
                }
                Value::Array(a) => a.iter().for_each(|v| walk(v, out)),
                _ => {}
            }
        }
        let mut out = Vec::new();
        walk(&serde_json::from_str(json).expect("json"), &mut out);
        out
    }
}

struct Frame {
    rule: usize,
    end: Regex,
}

fn regex(v: &Value) -> Result<Regex, String> {
    let src = v.as_str().ok_or("regex is not a string")?;
    if let Some(r) = REFUSED.iter().find(|r| src.contains(*r)) {
        return Err(format!(
            "regex `{src}` uses `{r}`, outside the supported subset"
        ));
    }
    if (1..=9).any(|d| src.contains(&format!("\\{d}"))) {
        return Err(format!("regex `{src}` uses a back-reference"));
    }
    Regex::new(src).map_err(|e| format!("regex `{src}`: {e}"))
}

fn captures(v: Option<&Value>) -> Result<Captured, String> {
    let Some(v) = v else { return Ok(Vec::new()) };
    let o: &Map<String, Value> = v.as_object().ok_or("captures is not an object")?;
    let mut out = Vec::new();
    for (k, c) in o {
        let n: usize = k
            .parse()
            .map_err(|_| format!("capture `{k}` is not a number"))?;
        let c = c.as_object().ok_or("capture is not an object")?;
        if let Some(k) = c.keys().find(|k| *k != "name") {
            return Err(format!("capture {n}: unsupported key `{k}`"));
        }
        let name = c
            .get("name")
            .and_then(Value::as_str)
            .ok_or("capture without name")?;
        out.push((n, name.to_string()));
    }
    out.sort();
    Ok(out)
}

fn push(out: &mut Vec<Token>, line: usize, text: &str, from: usize, to: usize, scopes: &[String]) {
    if from < to {
        out.push(Token {
            line,
            col: from,
            text: text[from..to].to_string(),
            scopes: scopes.to_vec(),
        });
    }
}

/// A match's tokens: its span cut at every capture's ends, each piece scoped by the
/// captures that contain it (in group order).
fn emit(
    out: &mut Vec<Token>,
    line: usize,
    text: &str,
    caps: &Captures,
    scopes: &[String],
    names: &Captured,
) {
    let whole = caps.get(0).unwrap();
    let groups: Vec<(usize, usize, &str)> = names
        .iter()
        .filter_map(|(n, name)| caps.get(*n).map(|m| (m.start(), m.end(), name.as_str())))
        .collect();
    let mut cuts = vec![whole.start(), whole.end()];
    for &(s, e, _) in &groups {
        cuts.extend([s, e]);
    }
    cuts.sort_unstable();
    cuts.dedup();
    for w in cuts.windows(2) {
        let mut s = scopes.to_vec();
        s.extend(
            groups
                .iter()
                .filter(|(a, b, _)| *a <= w[0] && w[1] <= *b)
                .map(|(_, _, n)| n.to_string()),
        );
        push(out, line, text, w[0], w[1], &s);
    }
}
