//! How text a user gave is shown inside a message: a name or key may hold terminal
//! escapes, bidirectional overrides, newlines or a megabyte of anything, and none of
//! that may reach the terminal as it is. Written by hand: the standard library's
//! `escape_debug` leaves bidirectional controls and other invisible format characters
//! as they are and does not bound the length.

use std::fmt::Write as _;

/// Characters of user text shown before it is cut.
const SHOWN: usize = 80;
/// Characters of a whole message shown before it is cut.
const MESSAGE: usize = 400;

/// Whether a character is shown escaped: control characters, and invisible or
/// bidirectional-control code points (zero-width spaces and joiners, direction marks,
/// embeddings, overrides and isolates, word joiners, the byte-order mark, tag
/// characters, interlinear annotation marks).
fn hidden(c: char) -> bool {
    c.is_control()
        || matches!(
            c as u32,
            0x00AD
                | 0x061C
                | 0x180E
                | 0x200B..=0x200F
                | 0x2028..=0x202E
                | 0x2060..=0x206F
                | 0xFEFF
                | 0xFFF9..=0xFFFB
                | 0xE0000..=0xE007F
        )
}

/// `n` with thousands separators: 1048576 → `1,048,576`.
fn thousands(n: usize) -> String {
    let digits = n.to_string();
    let mut out = String::new();
    for (i, d) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(d);
    }
    out
}

/// Appends the first `limit` characters of `text` to `out`, hidden characters but
/// those `kept` (and `quote` and `\`) escaped; returns whether `text` was cut.
fn escaped(out: &mut String, text: &str, limit: usize, quote: Option<char>, kept: &[char]) -> bool {
    for (i, c) in text.chars().enumerate() {
        if i == limit {
            return true;
        }
        if hidden(c) && !kept.contains(&c) {
            let _ = write!(out, "\\u{{{:x}}}", c as u32);
        } else if Some(c) == quote || (quote.is_some() && c == '\\') {
            out.push('\\');
            out.push(c);
        } else {
            out.push(c);
        }
    }
    false
}

/// User text inside a message, between `quote`s: hidden characters escaped as
/// `\u{1b}`, and text of more than 80 characters cut, with its full length stated:
/// `'aaaa…' (1,048,576 bytes)`.
pub fn user_text(text: &str, quote: char) -> String {
    let mut out = String::from(quote);
    let cut = escaped(&mut out, text, SHOWN, Some(quote), &[]);
    if cut {
        out.push('…');
    }
    out.push(quote);
    if cut {
        let _ = write!(out, " ({} bytes)", thousands(text.len()));
    }
    out
}

/// A whole message that may quote user text it did not render (a parser's, say):
/// hidden characters escaped, and more than 400 characters cut, with the full length.
pub fn user_message(message: &str) -> String {
    let mut out = String::new();
    if escaped(&mut out, message, MESSAGE, None, &[]) {
        let _ = write!(out, "… ({} bytes in all)", thousands(message.len()));
    }
    out
}

/// A message as printed to a terminal: hidden characters escaped as `\u{1b}`, except
/// line breaks and tabs, which messages use; nothing cut. The last guard, for text
/// that reached a message unrendered (a file name, an operating system's error).
pub fn terminal_safe(message: &str) -> String {
    let mut out = String::with_capacity(message.len());
    escaped(&mut out, message, usize::MAX, None, &['\n', '\t']);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hidden_characters_are_escaped() {
        assert_eq!(user_text("cup", '\''), "'cup'");
        assert_eq!(
            user_text("a\u{1b}[31mred\u{0}\n\u{202e}b", '"'),
            r#""a\u{1b}[31mred\u{0}\u{a}\u{202e}b""#
        );
        assert_eq!(user_text(r#"say "hi"\"#, '"'), r#""say \"hi\"\\""#);
        assert_eq!(user_message("line\u{7}\u{200b}"), r"line\u{7}\u{200b}");
        assert_eq!(
            terminal_safe("a\u{1b}[2J\u{202e}\n\tb\r"),
            "a\\u{1b}[2J\\u{202e}\n\tb\\u{d}"
        );
    }

    #[test]
    fn long_text_is_cut_with_its_length() {
        let long = "a".repeat(1 << 20);
        let shown = user_text(&long, '\'');
        assert_eq!(shown, format!("'{}…' (1,048,576 bytes)", "a".repeat(80)));
        assert_eq!(
            user_text(&"é".repeat(80), '\''),
            format!("'{}'", "é".repeat(80))
        );
        let m = user_message(&long);
        assert!(
            m.ends_with("… (1,048,576 bytes in all)") && m.len() < 500,
            "{m}"
        );
        assert_eq!(thousands(999), "999");
        assert_eq!(thousands(1000), "1,000");
    }
}
