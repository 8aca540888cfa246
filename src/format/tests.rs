use super::*;

fn fmt(text: &str) -> String {
    match format(FileId(0), text) {
        Ok(s) => s,
        Err(FormatError::Syntax(d)) => panic!("syntax errors: {d:?}"),
        Err(FormatError::Internal(why)) => {
            let tokens = crate::parse::file_tokens(text).expect("parses");
            panic!("{why}:\n{}", render(text, &tokens))
        }
    }
}

const UGLY: &str = "\
# header comment
use    lenses
let   w=2*pi   +
   1
metric   foo( A ,B:angle )=index 1-A*y^2/2   within r<1
law foo:period 2*pi/sqrt( A )
behaviour   wob  a:angle in lens=kim( a )



field   f
{
      frame 1280x800 px # trailing
   pixel 5um
 robot width 20 um ,   # why
    speed 20 um/s
  # own line comment

  lens a :turn 90deg in lens at(-1.5mm,0)radius 1.5 mm
  region r { boundary polygon (0,0)(6,0)
  # between
  (6,1)(0,1)mm
  map to disk }
  verify{ robot at (1 mm,0) heading -90 deg for 10 s
  expect turned - 90 deg within 1 deg


  }
}
";

const CANONICAL: &str = "\
# header comment
use lenses
let w = 2 * pi + 1
metric foo(A, B: angle) = index 1 - A * y^2 / 2 within r < 1
law foo: period 2 * pi / sqrt(A)
behaviour wob a: angle in lens = kim(a)

field f {
  frame 1280 x 800 px  # trailing
  pixel 5 um
  robot width 20 um,  # why
      speed 20 um/s
  # own line comment

  lens a: turn 90 deg in lens at (-1.5 mm, 0) radius 1.5 mm
  region r {
    boundary polygon (0, 0) (6, 0)
        # between
        (6, 1) (0, 1) mm
    map to disk
  }
  verify {
    robot at (1 mm, 0) heading -90 deg for 10 s
    expect turned -90 deg within 1 deg
  }
}
";

#[test]
fn an_ugly_layout_becomes_the_canonical_one() {
    assert_eq!(fmt(UGLY), CANONICAL);
    assert_eq!(fmt(CANONICAL), CANONICAL);
}

#[test]
fn long_statements_break_where_a_statement_goes_on() {
    let terms: Vec<String> = (0..30).map(|i| format!("a{i} * {i}")).collect();
    let src = format!("let x = {}\n", terms.join(" + "));
    let out = fmt(&src);
    assert!(out.lines().count() > 2, "{out}");
    for (k, line) in out.lines().enumerate() {
        assert!(line.len() <= WIDTH, "{line}");
        // Continuation lines are indented and the one before ends with an operator.
        if k > 0 {
            assert!(line.starts_with("    a"), "{out}");
        }
    }
    for line in out.lines().take(out.lines().count() - 1) {
        assert!(line.ends_with('+'), "{out}");
    }
    assert_eq!(fmt(&out), out);
}

#[test]
fn long_vertex_lists_are_columns() {
    let pts: Vec<String> = (0..16)
        .map(|i| format!("({}, {})", i as f64 * 0.25 - 1.0, -(i % 3) as f64 * 1.5))
        .collect();
    let src = format!(
        "field f {{\n  region r {{\n    boundary polygon {} mm\n    map to disk\n  }}\n}}\n",
        pts.join(" ")
    );
    let out = fmt(&src);
    let rows: Vec<&str> = out
        .lines()
        .filter(|l| l.trim_start().starts_with('('))
        .collect();
    assert!(rows.len() >= 2, "{out}");
    // Every row has its points at the same columns.
    let opens = |l: &str| -> Vec<usize> { l.match_indices('(').map(|(i, _)| i).collect() };
    let first = opens(rows[0]);
    for r in &rows {
        let o = opens(r);
        assert_eq!(&first[..o.len()], &o[..], "{out}");
        assert!(r.starts_with("      ("), "{out}");
    }
    // Decimal points in one column line up; padding stays outside the numbers.
    assert_eq!(
        rows[0],
        "      (-1,     0)   (-0.75, -1.5) (-0.5,  -3)   (-0.25,  0)   ( 0,    -1.5) ( 0.25, -3)"
    );
    assert!(out.contains("    boundary polygon\n"), "{out}");
    assert!(rows.last().unwrap().ends_with(") mm"), "{out}");
    assert_eq!(fmt(&out), out);
}

#[test]
fn comments_stay_where_they_were() {
    let src = "# a\nfield f { # b\n  # c\n  frame 10 x 10 px # d\n  # e\n} # f\n# g\n";
    assert_eq!(
        fmt(src),
        "# a\nfield f {  # b\n  # c\n  frame 10 x 10 px  # d\n  # e\n}  # f\n# g\n"
    );
}

#[test]
fn trailing_comments_of_neighbouring_lines_align() {
    let src = "field f {\n  frame 10 x 10 px # a\n  pixel 5 um # b\n\n  robot width 2 um # c\n}\n";
    assert_eq!(
        fmt(src),
        "field f {\n  frame 10 x 10 px  # a\n  pixel 5 um        # b\n\n  robot width 2 um  # c\n}\n"
    );
}

#[test]
fn a_file_with_syntax_errors_is_not_formatted() {
    assert!(matches!(
        format(FileId(0), "field f {\n  frame 1 x\n}\n"),
        Err(FormatError::Syntax(_))
    ));
}

#[test]
fn time_statements_format_canonically() {
    let ugly = "use lenses
field relay {
frame 3 mm x 2 mm
    phase a for 300 s { rally at (-1 mm,0) }
  fade   20 s
  cycle {
  phase b for 10 s {
    rally at (1 mm,0)
  }
    fade 2 s
  }
  frames 1 per s for 100 s
  background 1+0.5*sin(2*pi*t/60 s)
  lens l: turn 90 deg in lens at (0,0) radius 0.3 mm rotate (10 deg/s*t)
  region hall {
    boundary polygon (-1, -0.5) (1, -0.5) (1, 0.5) (-1, 0.5) mm
      phase b {
  rally at virtual (0, 0)
      }
  }
  verify {
    robot at (1 mm, 0) heading 0 deg for 900 s
    expect visit (-1 mm,0) within 50 um then   visit (1 mm, 0) within 50 um
    expect all arrive within 50 um of (1 mm, 0)   by 900 s
    expect no   collision within 20 um
  }
}
";
    let want = "use lenses
field relay {
  frame 3 mm x 2 mm
  phase a for 300 s {
    rally at (-1 mm, 0)
  }
  fade 20 s
  cycle {
    phase b for 10 s {
      rally at (1 mm, 0)
    }
    fade 2 s
  }
  frames 1 per s for 100 s
  background 1 + 0.5 * sin(2 * pi * t / 60 s)
  lens l: turn 90 deg in lens at (0, 0) radius 0.3 mm rotate (10 deg/s * t)
  region hall {
    boundary polygon (-1, -0.5) (1, -0.5) (1, 0.5) (-1, 0.5) mm
    phase b {
      rally at virtual (0, 0)
    }
  }
  verify {
    robot at (1 mm, 0) heading 0 deg for 900 s
    expect visit (-1 mm, 0) within 50 um then visit (1 mm, 0) within 50 um
    expect all arrive within 50 um of (1 mm, 0) by 900 s
    expect no collision within 20 um
  }
}
";
    assert_eq!(fmt(ugly), want);
    assert_eq!(fmt(want), want);
}
