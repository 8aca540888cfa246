//! pest errors to diagnostics a person can act on.

use pest::error::{Error, ErrorVariant, InputLocation};

use super::{Rule, tokens};
use crate::diagnostic::{Code, Diagnostic};
use crate::source::{FileId, Span, floor_char_boundary};

/// Keywords that only a `volume` has.
const VOLUME_WORDS: [&str; 5] = ["kw_axis", "kw_elevation", "kw_box", "kw_voxel", "kw_volume"];

pub(crate) fn syntax_error(file: FileId, text: &str, base: usize, e: &Error<Rule>) -> Diagnostic {
    let at = base
        + match e.location {
            InputLocation::Pos(p) => p,
            InputLocation::Span((p, _)) => p,
        };
    // The parser may have got further inside the statement than where it reports
    // (a whole item fails at its first word): the furthest attempt is where the
    // text went wrong, and what it wanted there is what to say.
    let further = e
        .parse_attempts()
        .map(|a| base + a.max_position)
        .filter(|&m| m > at && m <= text.len());
    let at = further.unwrap_or(at);
    let mut at = floor_char_boundary(text, at.min(text.len()));
    let (found, mut len) = found_token(&text[at..]);
    // At a statement's end, point just after its last token (the parser's copy of
    // the text has blanks where comments were).
    if text[at..].starts_with('\n') || at == text.len() {
        let before = text[..at].trim_end_matches([' ', '\t', '\r']).len();
        if before < at && !text[..before].ends_with('\n') && before > 0 {
            at = before;
            len = 1;
        }
    }
    let mut wanted: Vec<String> = Vec::new();
    // Outside a volume, the words only a volume has are not worth suggesting.
    let in_volume = text[base..].starts_with("volume");
    if let (None, ErrorVariant::ParsingError { positives, .. }) = (further, &e.variant) {
        for r in positives {
            let name = format!("{r:?}");
            if !in_volume && VOLUME_WORDS.contains(&name.as_str()) {
                continue;
            }
            let d = match name.strip_prefix("kw_") {
                Some(k) => Some(format!("`{k}`")),
                None => describe(*r).map(str::to_string),
            };
            if let Some(d) = d
                && !wanted.contains(&d)
            {
                wanted.push(d);
            }
        }
    }
    if let Some(attempts) = e.parse_attempts() {
        for t in attempts.expected_tokens() {
            if t.to_string() == "\n" {
                let s = "the end of the line".to_string();
                if !wanted.contains(&s) {
                    wanted.push(s);
                }
                continue;
            }
            let s = format!("`{t}`");
            // Blanks and comments may stand anywhere: not worth naming.
            let blank = t.to_string().trim().is_empty() || t.to_string() == "#";
            let keep = (further.is_some() && !blank)
                || matches!(
                    t.to_string().as_str(),
                    "}" | ")" | "(" | "{" | "," | ":" | "=" | "x"
                );
            if keep && !wanted.contains(&s) {
                wanted.push(s);
            }
        }
    }
    // Keywords first: they are what people type next.
    wanted.sort_by_key(|w| !w.starts_with('`'));
    const SHOWN: usize = 8;
    let expected = match wanted.len() {
        0 => "something else".to_string(),
        1 => wanted[0].clone(),
        n if n > SHOWN => format!("{}, …", wanted[..SHOWN].join(", ")),
        n => format!("{} or {}", wanted[..n - 1].join(", "), wanted[n - 1]),
    };
    let span = Span::new(file, at, at + len);
    if let Some((kw, needs)) = keyword_before(&text[..at])
        && wanted
            .iter()
            .any(|w| w == "an expression" || w.starts_with("a point"))
    {
        return Diagnostic::error(Code::Syntax, format!("`{kw}` needs {needs}, found {found}"))
            .label(span, format!("expected {needs} after `{kw}`"))
            .help(match found.as_str() {
                "the end of the line" => {
                    "a statement ends at the end of its line: give the value on the same line"
                        .to_string()
                }
                _ => help_for(&found),
            });
    }
    let ends_here = wanted.iter().any(|w| w == "the end of the line");
    let is_word = found.starts_with('`') && found[1..].starts_with(|c: char| c.is_alphabetic());
    let line_start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    let starts_line = line_start > 0 && text[line_start..at].trim().is_empty();
    let help = if starts_line && is_word {
        // Likely the rest of the statement above, on a line of its own.
        format!(
            "{found} does not start a statement here; if it belongs to the line above, join \
             them: a statement ends at the end of its line unless the line ends with a comma \
             or an operator, inside brackets, or before a line starting with `(`"
        )
    } else if ends_here && is_word {
        format!("{found} cannot continue this statement; each statement has a line of its own")
    } else {
        help_for(&found)
    };
    Diagnostic::error(Code::Syntax, format!("expected {expected}, found {found}"))
        .label(
            span,
            if found == "the end of the line" {
                "the line ends here".to_string()
            } else if wanted.len() > 3 {
                format!("unexpected {found}")
            } else {
                format!("expected {expected}")
            },
        )
        .help(help)
}

/// The token at the error, for "found ...", and its length in bytes.
fn found_token(rest: &str) -> (String, usize) {
    let Some(c) = rest.chars().next() else {
        return ("the end of the file".into(), 0);
    };
    if c.is_alphanumeric() || c == '_' || c == '.' {
        let len = rest
            .char_indices()
            .find(|&(_, ch)| !(ch.is_alphanumeric() || ch == '_' || ch == '.'))
            .map_or(rest.len(), |(i, _)| i);
        let word = &rest[..len];
        let shown: String = word.chars().take(40).collect();
        let ell = if shown.len() < word.len() { "…" } else { "" };
        return (format!("`{shown}{ell}`"), len);
    }
    if c == '\n' {
        return ("the end of the line".into(), 1);
    }
    (format!("`{c}`"), c.len_utf8())
}

/// The keyword just before `before`'s end, if it is one that takes a value, and
/// what that value is.
fn keyword_before(before: &str) -> Option<(&str, &'static str)> {
    let t = before.trim_end();
    if t.len() < before.len() && before[t.len()..].contains('\n') {
        return None;
    }
    // The byte after the last character that cannot be part of a keyword (which
    // may be several bytes long, like `µ`).
    let start = t
        .char_indices()
        .rfind(|&(_, c)| !(c.is_ascii_alphanumeric() || c == '_'))
        .map_or(0, |(i, c)| i + c.len_utf8());
    let kw = &t[start..];
    let needs = match kw {
        "radius" | "scale" | "pixel" | "width" | "blur" | "fwhm" => "a length",
        "rotate" | "heading" | "spread" => "an angle",
        "at" | "from" | "of" => "a point `(x, y)`",
        "speed" => "a speed",
        "sensor" => "a size",
        "for" => "a time",
        "background" => "an intensity",
        "gamma" | "floor" => "a number",
        "least" => "a count",
        _ => return None,
    };
    Some((kw, needs))
}

fn help_for(found: &str) -> String {
    match found {
        "the end of the file" => "the program stops in the middle of a statement".into(),
        _ => "see docs/language.md for the statements and their order".into(),
    }
}

/// What a grammar rule is called in messages; `None` hides helper rules.
fn describe(r: Rule) -> Option<&'static str> {
    Some(match r {
        Rule::top_item => "`use`, `let`, `metric`, `law`, `behaviour` or `field`",
        Rule::law_def => "`law`",
        Rule::law_body => "`:`",
        Rule::use_stmt => "`use`",
        Rule::let_stmt => "`let`",
        Rule::metric_def => "`metric`",
        Rule::behaviour_def => "`behaviour`",
        Rule::field_def => "`field`",
        Rule::ident | Rule::var | Rule::callee => "a name",
        Rule::word | Rule::phrase_word | Rule::pattern_word => "a word",
        Rule::expr | Rule::paren | Rule::call | Rule::neg => "an expression",
        Rule::quantity | Rule::number => "a number",
        Rule::integer | Rule::vertex_index => "a whole number",
        Rule::unit => "a unit",
        Rule::point => "a point `(x, y)`",
        Rule::string => "a quoted path",
        Rule::params => "`(`",
        Rule::param | Rule::slot => "a parameter",
        Rule::metric_kind => "`index` or `intensity`",
        Rule::footprint => "`within`",
        Rule::target => "a metric",
        r if r == Rule::infix || tokens::is_operator_rule(r) => "an operator",
        Rule::frame_stmt
        | Rule::pixel_stmt
        | Rule::origin_stmt
        | Rule::robot_stmt
        | Rule::background_stmt
        | Rule::projector_stmt
        | Rule::lens_stmt
        | Rule::region_def
        | Rule::verify_def
        | Rule::place_stmt
        | Rule::frames_stmt
        | Rule::cycle_def
        | Rule::fade_stmt
        | Rule::phrase => "a field statement",
        Rule::phase_def | Rule::region_phase => "`phase`",
        Rule::phase_for => "`for`",
        Rule::origin_named => "`center`/`bottom left`/`top left`",
        Rule::robot_opt | Rule::robot_key | Rule::sensor_key => {
            "`width`, `speed`, `min turn radius`, `saturation` or `sensor`"
        }
        Rule::projector_opt | Rule::projector_key | Rule::blur_key | Rule::white_opt => {
            "`gamma`, `floor`, `blur` or `white`"
        }
        Rule::blur_fwhm => "`fwhm`",
        Rule::phrase_arg => "an argument",
        Rule::at_opt => "`at`",
        Rule::radius_opt => "`radius`",
        Rule::scale_opt => "`scale`",
        Rule::rotate_opt => "`rotate`",
        Rule::compose_opt => "`compose`",
        Rule::boundary_stmt | Rule::map_stmt | Rule::exit_stmt => "a region statement",
        Rule::map_disk | Rule::map_strip | Rule::map_rectangle => {
            "`disk`, `strip ends I, J` or `rectangle corners I, J, K, L`"
        }
        Rule::index_list => "vertex numbers",
        Rule::robot_one | Rule::robots_stmt | Rule::model_stmt | Rule::expect_stmt => {
            "a verify statement"
        }
        Rule::layout_at | Rule::layout_line | Rule::layout_grid => "`at`, `from` or `grid`",
        Rule::heading_opt => "`heading`",
        Rule::spread_opt => "`spread`",
        Rule::for_opt => "`for`",
        Rule::model_name => "`geodesic` or `finite`",
        Rule::quantifier | Rule::q_all | Rule::q_none | Rule::q_at_least | Rule::q_at_most => {
            "`all`/`none`/`at least`/`at most`"
        }
        Rule::e_arrive
        | Rule::e_no_wall
        | Rule::e_turned
        | Rule::e_returns
        | Rule::e_period
        | Rule::e_no_collision
        | Rule::e_visit
        | Rule::visit_stop
        | Rule::e_leaves => "an expectation",
        Rule::arrive_by | Rule::by_time => "`by`",
        Rule::leaves_frame | Rule::leaves_by => "`frame` or `by NAME`",
        Rule::box_stmt | Rule::voxel_stmt => "a volume statement",
        Rule::on_clause | Rule::on_target => "`on field` or `on image`",
        Rule::vary_clause | Rule::noise_clause | Rule::samples_stmt => "a verify statement",
        Rule::vary_item | Rule::vary_key => {
            "`speed`, `width`, `sensor`, `heading`, `start` or `turn bias`"
        }
        Rule::noise_item | Rule::noise_key => "`rotation` or `position`",
        Rule::noise_number => "a number",
        Rule::diffusion_unit => "a diffusion unit (`rad^2/s`, `um^2/s`)",
        Rule::confidence => "`with confidence`",
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::keyword_before;

    #[test]
    fn a_keyword_after_a_multibyte_character_is_found() {
        // `µ` is two bytes: the keyword starts after both (found by the fuzzer).
        assert_eq!(keyword_before("20 µradius").map(|k| k.0), Some("radius"));
        assert_eq!(keyword_before("µ"), None);
        assert_eq!(
            keyword_before("at (0, 0) radius "),
            Some(("radius", "a length"))
        );
    }
}
