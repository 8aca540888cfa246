//! Arbitrary input never panics: the front end returns a result or diagnostics
//! whose spans lie inside the file.

use proptest::prelude::*;
use stmc::resolve::{self, SearchPath};
use stmc::source::Sources;

fn check(bytes: Vec<u8>) {
    let mut sources = Sources::new();
    let out = resolve::resolve_bytes(
        &mut sources,
        "fuzz.stm",
        None,
        bytes,
        &SearchPath::default(),
    );
    for d in &out.diagnostics {
        for l in &d.labels {
            let len = sources.text(l.span.file).len() as u32;
            assert!(
                l.span.lo <= l.span.hi && l.span.hi <= len,
                "span {:?} outside a file of {len} bytes: {}",
                l.span,
                d.message
            );
        }
    }
    // A program without errors is complete; with errors at least one has a place.
    if out.has_errors() {
        assert!(out.diagnostics.iter().any(|d| d.primary_span().is_some()));
    }
}

const TOKENS: &[&str] = &[
    "use",
    "lenses",
    "\"x.stm\"",
    "let",
    "metric",
    "behaviour",
    "field",
    "frame",
    "pixel",
    "origin",
    "robot",
    "robots",
    "background",
    "projector",
    "lens",
    "region",
    "verify",
    "boundary",
    "polygon",
    "map",
    "to",
    "strip",
    "ends",
    "disk",
    "rectangle",
    "corners",
    "expect",
    "arrive",
    "within",
    "of",
    "turned",
    "no",
    "wall",
    "contact",
    "at",
    "radius",
    "scale",
    "rotate",
    "heading",
    "spread",
    "for",
    "index",
    "intensity",
    "turn",
    "rally",
    "in",
    "f",
    "a",
    "r",
    "x",
    "y",
    "theta:",
    "angle",
    "=",
    ":",
    ",",
    "(",
    ")",
    "{",
    "}",
    "+",
    "-",
    "*",
    "/",
    "^",
    "<",
    ">=",
    "1",
    "0",
    "2.5e3",
    "1e400",
    "90",
    "deg",
    "mm",
    "um",
    "px",
    "s",
    "um/s",
    "%",
    "#c\n",
    "\n",
    " ",
    "µm",
    "x",
];

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        check(bytes);
    }

    #[test]
    fn token_soup(tokens in proptest::collection::vec(proptest::sample::select(TOKENS), 0..120)) {
        check(tokens.join(" ").into_bytes());
    }

    #[test]
    fn mutated_examples(which in 0usize..8, at in 0usize..2000, cut in 0usize..40, insert in proptest::sample::select(TOKENS)) {
        let names = ["rally", "fisheye", "grin", "turn90", "turn180", "eaton_vs_kim", "maze", "sorter"];
        let text = std::fs::read_to_string(format!("examples/{}.stm", names[which])).unwrap();
        let mut b = text.into_bytes();
        let at = at.min(b.len());
        let end = (at + cut).min(b.len());
        b.splice(at..end, insert.bytes());
        check(b);
    }
}
