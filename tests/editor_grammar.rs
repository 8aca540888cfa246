//! The VS Code grammar (editors/vscode/syntaxes/stm.tmLanguage.json), run by the
//! small TextMate engine in tests/textmate: it scopes every example and library file
//! completely, gives the expected scopes on hand-written lines, reports what it does
//! not know, and covers every keyword of grammar/stm.pest and every behaviour, metric
//! and builtin of the library, so that the two grammars cannot drift apart.

mod textmate;

use std::path::{Path, PathBuf};

use textmate::{Grammar, Token};

const GRAMMAR: &str = "editors/vscode/syntaxes/stm.tmLanguage.json";

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn read(rel: &str) -> String {
    std::fs::read_to_string(root().join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

fn grammar() -> Grammar {
    Grammar::load(&read(GRAMMAR)).unwrap_or_else(|e| panic!("{GRAMMAR}: {e}"))
}

/// Non-blank text that no rule scoped.
fn untokenised(tokens: &[Token]) -> Vec<&Token> {
    tokens
        .iter()
        .filter(|t| t.scopes.len() == 1 && !t.text.trim().is_empty())
        .collect()
}

/// The innermost scope of the first token whose text is `text`.
fn scope_of<'a>(tokens: &'a [Token], text: &str) -> &'a str {
    tokens
        .iter()
        .find(|t| t.text == text)
        .unwrap_or_else(|| panic!("no token `{text}` in {tokens:#?}"))
        .scope()
}

fn stm_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).expect("readable dir") {
        let p = e.expect("entry").path();
        if p.is_dir() {
            stm_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "stm") {
            out.push(p);
        }
    }
}

#[test]
fn every_example_and_library_file_is_scoped_completely() {
    let g = grammar();
    let mut files = Vec::new();
    stm_files(&root().join("examples"), &mut files);
    stm_files(&root().join("lib"), &mut files);
    files.sort();
    assert!(files.len() >= 10, "found only {files:?}");
    for f in &files {
        let text = std::fs::read_to_string(f).expect("readable");
        let tokens = g.tokenize(&text);
        let rest = untokenised(&tokens);
        assert!(
            rest.is_empty(),
            "{}: text no rule scopes: {:?}",
            f.display(),
            rest.iter()
                .map(|t| (t.line, t.col, &t.text))
                .collect::<Vec<_>>()
        );
        // Whatever is tokenised is the whole text, in order.
        let joined: String = tokens.iter().map(|t| t.text.as_str()).collect();
        let expected: String = text.lines().collect();
        assert_eq!(joined, expected, "{}", f.display());
    }
}

#[test]
fn hand_written_lines_get_the_expected_scopes() {
    let g = grammar();
    let t = g.tokenize(
        "use lenses\n\
         metric grin(A) = index 1 - A * y^2 / 2 within r < 1\n\
         law grin: period 2 * pi / sqrt(A)\n\
         law grin: period across y\n\
         field maze {\n\
         frame 1280 x 800 px  # the frame\n\
         robot width 20 um, speed 20 um/s\n\
         projector response \"gamma22.csv\"\n\
         lens a: turn 90 deg in lens at (0, 0) radius 0.5 mm\n\
         rally at (1, 0.5) mm\n\
         region corridor {\n\
         verify inbound {\n\
         noise rotation 1.5e-3 rad^2/s\n\
         expect all arrive within 50 um\n\
         }\n\
         behaviour turn theta: angle in lens = eaton(theta)\n",
    );
    assert!(untokenised(&t).is_empty(), "{:?}", untokenised(&t));
    for (text, scope) in [
        ("use", "keyword.control.import.stm"),
        ("lenses", "entity.name.namespace.stm"),
        ("metric", "storage.type.metric.stm"),
        ("grin", "entity.name.function.metric.stm"),
        ("=", "keyword.operator.assignment.stm"),
        ("index", "keyword.other.law.stm"),
        ("-", "keyword.operator.arithmetic.stm"),
        ("*", "keyword.operator.arithmetic.stm"),
        ("^", "keyword.operator.arithmetic.stm"),
        ("<", "keyword.operator.comparison.stm"),
        ("y", "variable.language.coordinate.stm"),
        ("A", "variable.other.stm"),
        ("law", "storage.type.law.stm"),
        ("period", "keyword.control.expect.stm"),
        ("across", "keyword.other.law.stm"),
        ("pi", "constant.language.math.stm"),
        ("sqrt", "support.function.builtin.stm"),
        ("behaviour", "storage.type.behaviour.stm"),
        ("angle", "support.type.stm"),
        ("eaton", "entity.name.function.call.stm"),
        ("field", "storage.type.block.stm"),
        ("maze", "entity.name.section.stm"),
        ("frame", "keyword.other.stm"),
        ("1280", "constant.numeric.stm"),
        ("x", "keyword.operator.by.stm"),
        ("px", "keyword.other.unit.stm"),
        ("#", "punctuation.definition.comment.stm"),
        (" the frame", "comment.line.number-sign.stm"),
        ("robot", "keyword.other.stm"),
        ("20", "constant.numeric.stm"),
        ("um", "keyword.other.unit.stm"),
        ("um/s", "keyword.other.unit.stm"),
        (",", "punctuation.separator.comma.stm"),
        ("gamma22.csv", "string.quoted.double.stm"),
        ("lens", "storage.type.stm"),
        ("a", "entity.name.variable.stm"),
        ("turn", "support.function.library.stm"),
        ("90", "constant.numeric.stm"),
        ("deg", "keyword.other.unit.stm"),
        ("at", "keyword.other.stm"),
        ("0.5", "constant.numeric.stm"),
        ("mm", "keyword.other.unit.stm"),
        ("rally", "support.function.library.stm"),
        ("region", "storage.type.block.stm"),
        ("corridor", "entity.name.section.stm"),
        ("verify", "storage.type.block.stm"),
        ("inbound", "entity.name.section.stm"),
        ("1.5e-3", "constant.numeric.stm"),
        ("rad^2/s", "keyword.other.unit.stm"),
        ("expect", "keyword.control.expect.stm"),
        ("{", "punctuation.section.block.begin.stm"),
        ("}", "punctuation.section.block.end.stm"),
    ] {
        assert_eq!(scope_of(&t, text), scope, "`{text}`");
    }
    // Time: phases, fades, frames, `t` and the expectations in time.
    let time = g.tokenize(
        "phase gather for 300 s {\n\
         fade 20 s\n\
         cycle {\n\
         frames 4 per s for 600 s\n\
         lens l: turn 90 deg in lens at (0, 0) radius 1 mm rotate (10 deg/s * t)\n\
         expect visit (1 mm, 0) within 50 um then visit (0, 0) within 50 um\n\
         expect no collision within 20 um\n",
    );
    assert!(untokenised(&time).is_empty(), "{:?}", untokenised(&time));
    for (text, scope) in [
        ("phase", "keyword.other.stm"),
        ("gather", "entity.name.section.stm"),
        ("fade", "keyword.other.stm"),
        ("cycle", "keyword.other.stm"),
        ("frames", "keyword.other.stm"),
        ("per", "keyword.other.stm"),
        ("deg/s", "keyword.other.unit.stm"),
        ("t", "variable.language.coordinate.stm"),
        ("visit", "keyword.control.expect.stm"),
        ("then", "keyword.control.expect.stm"),
        ("collision", "keyword.control.expect.stm"),
    ] {
        assert_eq!(scope_of(&time, text), scope, "`{text}`");
    }
    // `(1, 0.5) mm`: the unit after a point.
    let line: Vec<&Token> = t.iter().filter(|t| t.line == 10).collect();
    assert_eq!(
        line.last().map(|t| (t.text.as_str(), t.scope())),
        Some(("mm", "keyword.other.unit.stm"))
    );
    // The string's quotes, and a string left open ends with its line.
    assert_eq!(
        scope_of(&t, "\""),
        "punctuation.definition.string.begin.stm"
    );
    let open = g.tokenize("projector response \"open\nrobot width 1 um\n");
    assert_eq!(scope_of(&open, "robot"), "keyword.other.stm");
}

#[test]
fn unknown_constructs_are_reported() {
    let g = grammar();
    let t = g.tokenize("robot width 20 um @ speed 20 um/s\nlet $a = 1; b\n");
    let rest: Vec<(usize, String)> = untokenised(&t)
        .iter()
        .map(|t| (t.line, t.text.trim().to_string()))
        .collect();
    assert_eq!(
        rest,
        [
            (1, "@".to_string()),
            (2, "$".to_string()),
            (2, ";".to_string())
        ]
    );
}

/// Every string literal of grammar/stm.pest, with the rule it appears in.
fn pest_literals() -> Vec<(String, String)> {
    let src = read("grammar/stm.pest");
    let rule = fancy_regex::Regex::new(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*=").unwrap();
    let lit = fancy_regex::Regex::new(r#"(\^?)"((?:[^"\\]|\\.)*)""#).unwrap();
    let mut current = String::new();
    let mut out = Vec::new();
    for line in src.lines() {
        let code = line.split("//").next().unwrap_or("");
        if let Some(c) = rule.captures(code).unwrap() {
            current = c[1].to_string();
        }
        for c in lit.captures_iter(code) {
            let c = c.unwrap();
            // `^"e"` is the number's exponent, which the number tests cover.
            if c[1].is_empty() {
                out.push((current.clone(), c[2].to_string()));
            }
        }
    }
    out
}

#[test]
fn every_keyword_unit_and_operator_of_the_pest_grammar_is_scoped() {
    let g = grammar();
    let lits = pest_literals();
    assert!(lits.len() > 150, "read only {} literals", lits.len());
    let words = fancy_regex::Regex::new(r"^[A-Za-z]+( [A-Za-z]+)*$").unwrap();
    let mut missing = Vec::new();
    for (rule, lit) in &lits {
        match rule.as_str() {
            // Lexical rules the comment, string, number and identifier cases test.
            "WHITESPACE" | "COMMENT" | "eol" | "number" | "string" | "string_inner" | "ident"
            | "ident_char" => {}
            "unit" | "diffusion_unit" => {
                let t = g.tokenize(&format!("1 {lit}"));
                if t.last().map(Token::scope) != Some("keyword.other.unit.stm")
                    || t.last().map(|t| t.text.as_str()) != Some(lit.as_str())
                {
                    missing.push(format!("unit `{lit}` ({rule}): {t:?}"));
                }
            }
            _ if words.is_match(lit).unwrap() => {
                for w in lit.split(' ') {
                    // The axis of `period across y` is a coordinate.
                    if rule == "across_axis" {
                        let t = g.tokenize(&format!("law m: period across {w}"));
                        let s = t.last().map(Token::scope);
                        if s != Some("variable.language.coordinate.stm") {
                            missing.push(format!("axis `{w}` ({rule}) is {s:?}"));
                        }
                        continue;
                    }
                    // `x` is a keyword only between two values (`frame 1280 x 800 px`);
                    // elsewhere it is the coordinate.
                    // `s` is a keyword only in `frames 4 per s`; elsewhere a unit or a name.
                    let line = if w == "x" {
                        "frame 1 x 2 px".to_string()
                    } else if rule == "kw_s" {
                        "frames 4 per s".to_string()
                    } else {
                        w.to_string()
                    };
                    let t = g.tokenize(&line);
                    let s = scope_of(&t, w);
                    let known = [
                        "keyword.",
                        "storage.type",
                        "constant.language",
                        "support.function",
                    ];
                    if !known.iter().any(|k| s.starts_with(k)) {
                        missing.push(format!("keyword `{w}` ({rule}) is {s}"));
                    }
                }
            }
            _ => {
                let t = g.tokenize(&format!("a {lit} b"));
                let s = scope_of(&t, lit);
                if !(s.starts_with("keyword.operator") || s.starts_with("punctuation.")) {
                    missing.push(format!("operator `{lit}` ({rule}) is {s}"));
                }
            }
        }
    }
    assert!(missing.is_empty(), "{}", missing.join("\n"));
}

#[test]
fn every_library_behaviour_metric_and_builtin_is_scoped() {
    let g = grammar();
    let mut words = Vec::new();
    let mut libs = Vec::new();
    stm_files(&root().join("lib"), &mut libs);
    for f in libs {
        for line in std::fs::read_to_string(f).expect("readable").lines() {
            if let Some(rest) = line.strip_prefix("metric ") {
                words.extend(rest.split(['(', ' ']).next().map(str::to_string));
            }
            if let Some(rest) = line.strip_prefix("behaviour ") {
                // Pattern words, not `name: type` slots.
                let pattern = rest.split('=').next().unwrap_or("");
                let mut it = pattern.split_whitespace().peekable();
                while let Some(w) = it.next() {
                    if w.ends_with(':') {
                        it.next();
                    } else {
                        words.push(w.to_string());
                    }
                }
            }
        }
    }
    assert!(words.len() > 15, "read only {words:?}");
    for w in &words {
        let t = g.tokenize(w);
        let s = scope_of(&t, w);
        assert!(
            s.starts_with("support.function")
                || s.starts_with("keyword.")
                || s.starts_with("storage.type"),
            "library word `{w}` is {s}"
        );
    }
    for (name, _) in stmc::ir::Builtin::ALL {
        let t = g.tokenize(&format!("{name}(x)"));
        assert_eq!(
            scope_of(&t, name),
            "support.function.builtin.stm",
            "`{name}`"
        );
    }
}

#[test]
fn the_engine_refuses_what_it_does_not_implement() {
    for (grammar, why) in [
        (r#"{"scopeName":"s","patterns":[{"match":"\\Ga"}]}"#, "\\G"),
        (
            r#"{"scopeName":"s","patterns":[{"begin":"(a)","end":"\\1"}]}"#,
            "back-reference",
        ),
        (
            r##"{"scopeName":"s","patterns":[{"include":"#nope"}]}"##,
            "no such",
        ),
        (
            r#"{"scopeName":"s","patterns":[{"match":"a","while":"b"}]}"#,
            "unsupported key",
        ),
        (
            r#"{"scopeName":"s","patterns":[{"include":"source.js"}]}"#,
            "only #name",
        ),
    ] {
        let e = Grammar::load(grammar)
            .err()
            .unwrap_or_else(|| panic!("{grammar} loaded"));
        assert!(e.contains(why), "{grammar}: {e}");
    }
}

#[test]
fn the_vscode_extension_points_at_the_grammar() {
    let pkg: serde_json::Value =
        serde_json::from_str(&read("editors/vscode/package.json")).unwrap();
    let lang = &pkg["contributes"]["languages"][0];
    assert_eq!(lang["id"], "stm");
    assert!(
        lang["extensions"]
            .as_array()
            .unwrap()
            .iter()
            .any(|e| e == ".stm")
    );
    let conf = lang["configuration"].as_str().unwrap();
    let conf: serde_json::Value =
        serde_json::from_str(&read(&format!("editors/vscode/{conf}"))).unwrap();
    assert_eq!(conf["comments"]["lineComment"], "#");
    let gr = &pkg["contributes"]["grammars"][0];
    assert_eq!(gr["language"], "stm");
    assert_eq!(gr["scopeName"], grammar().scope_name());
    let path = format!("editors/vscode/{}", gr["path"].as_str().unwrap());
    assert_eq!(
        std::fs::canonicalize(root().join(path)).unwrap(),
        std::fs::canonicalize(root().join(GRAMMAR)).unwrap()
    );
}
