//! Our spans are byte offsets; LSP positions are (line, character) with characters
//! counted in the encoding negotiated at `initialize`: UTF-8 bytes when the client
//! offers it, else UTF-16 code units (the protocol's default).

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    Utf8,
    Utf16,
}

impl Encoding {
    /// The best the client offers (`general.positionEncodings`).
    pub fn negotiate(offered: &[&str]) -> Encoding {
        if offered.contains(&"utf-8") {
            Encoding::Utf8
        } else {
            Encoding::Utf16
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Encoding::Utf8 => "utf-8",
            Encoding::Utf16 => "utf-16",
        }
    }
}

/// The (line, character) of a byte offset (clamped into the text, onto a char boundary).
pub fn position(text: &str, offset: usize, enc: Encoding) -> (u32, u32) {
    let offset = crate::source::floor_char_boundary(text, offset.min(text.len()));
    let before = &text[..offset];
    let line = before.matches('\n').count();
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    let col = &text[start..offset];
    let character = match enc {
        Encoding::Utf8 => col.len(),
        Encoding::Utf16 => col.encode_utf16().count(),
    };
    (line as u32, character as u32)
}

/// The byte offset of a (line, character) position (clamped to the line's end and
/// the text's end; inside a character: its start).
pub fn offset(text: &str, line: u32, character: u32, enc: Encoding) -> usize {
    let mut start = 0;
    for _ in 0..line {
        match text[start..].find('\n') {
            Some(i) => start += i + 1,
            None => return text.len(),
        }
    }
    let end = text[start..].find('\n').map_or(text.len(), |i| start + i);
    let mut units = 0;
    for (i, c) in text[start..end].char_indices() {
        let w = match enc {
            Encoding::Utf8 => c.len_utf8(),
            Encoding::Utf16 => c.len_utf16(),
        };
        if units + w > character as usize {
            return start + i;
        }
        units += w;
    }
    end
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_bytes_or_utf16_units() {
        let t = "a\n  µm x\n";
        // `x` is byte 8: line 1, after two spaces, `µ` (2 bytes, 1 unit) and `m `.
        assert_eq!(position(t, 8, Encoding::Utf8), (1, 6));
        assert_eq!(position(t, 8, Encoding::Utf16), (1, 5));
        assert_eq!(position(t, 0, Encoding::Utf8), (0, 0));
        assert_eq!(position(t, 999, Encoding::Utf8), (2, 0));
        // Inside `µ`: the start of the character.
        assert_eq!(position(t, 5, Encoding::Utf16), (1, 2));
        assert_eq!(Encoding::negotiate(&["utf-16", "utf-8"]), Encoding::Utf8);
        // And back.
        assert_eq!(offset(t, 1, 6, Encoding::Utf8), 8);
        assert_eq!(offset(t, 1, 5, Encoding::Utf16), 8);
        assert_eq!(offset(t, 1, 3, Encoding::Utf8), 4); // inside `µ`
        assert_eq!(offset(t, 0, 99, Encoding::Utf8), 1);
        assert_eq!(offset(t, 9, 0, Encoding::Utf8), t.len());
        assert_eq!(Encoding::negotiate(&[]), Encoding::Utf16);
    }
}
