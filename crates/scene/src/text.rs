//! Input files as text: UTF-8, with a byte-order mark skipped; UTF-16 and UTF-32
//! recognised by theirs and refused with what to do; invalid UTF-8 refused at the
//! line and column of its first bad byte.

use crate::SceneError;

/// The encoding that `bytes` declare by a UTF-16 or UTF-32 byte-order mark, if any.
pub fn foreign_encoding(bytes: &[u8]) -> Option<&'static str> {
    const BOMS: [(&[u8], &str); 4] = [
        (&[0x00, 0x00, 0xFE, 0xFF], "UTF-32 (big-endian)"),
        (&[0xFF, 0xFE, 0x00, 0x00], "UTF-32 (little-endian)"),
        (&[0xFE, 0xFF], "UTF-16 (big-endian)"),
        (&[0xFF, 0xFE], "UTF-16 (little-endian)"),
    ];
    BOMS.iter()
        .find(|(bom, _)| bytes.starts_with(bom))
        .map(|&(_, encoding)| encoding)
}

/// Why bytes are not UTF-8 text.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TextFault {
    /// A UTF-16 or UTF-32 byte-order mark: the text is in that encoding.
    Foreign(&'static str),
    /// Not UTF-8 from this byte on.
    Invalid {
        /// 1-based line of the bad byte.
        line: usize,
        /// 1-based column (in characters) of the bad byte.
        column: usize,
        /// The bad byte.
        byte: u8,
        /// Its offset from the start of the bytes.
        offset: usize,
    },
}

/// `bytes` as UTF-8 text, a UTF-8 byte-order mark skipped; callers word the fault
/// (a file, a batch line and a request body each say what to do differently).
pub fn utf8_text(bytes: &[u8]) -> Result<&str, TextFault> {
    if let Some(encoding) = foreign_encoding(bytes) {
        return Err(TextFault::Foreign(encoding));
    }
    let bytes = bytes.strip_prefix(UTF8_BOM).unwrap_or(bytes);
    std::str::from_utf8(bytes).map_err(|e| invalid_at(bytes, e.valid_up_to()))
}

const UTF8_BOM: &[u8] = &[0xEF, 0xBB, 0xBF];

/// The fault of `bytes`, valid UTF-8 up to `valid_up_to`.
fn invalid_at(bytes: &[u8], valid_up_to: usize) -> TextFault {
    let valid = &bytes[..valid_up_to];
    let line = valid.iter().filter(|&&b| b == b'\n').count() + 1;
    let line_start = valid.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    // Valid up to here, so this is the column in characters.
    let column = String::from_utf8_lossy(&valid[line_start..])
        .chars()
        .count()
        + 1;
    TextFault::Invalid {
        line,
        column,
        byte: bytes[valid_up_to],
        offset: valid_up_to,
    }
}

impl TextFault {
    /// The 1-based line and column of the fault (1:1 for a foreign encoding).
    pub fn position(&self) -> (usize, usize) {
        match *self {
            TextFault::Foreign(_) => (1, 1),
            TextFault::Invalid { line, column, .. } => (line, column),
        }
    }

    /// What is wrong with `subject` ("the file"), then `remedy` ("save it as UTF-8").
    pub fn message(&self, subject: &str, remedy: &str) -> String {
        match *self {
            TextFault::Foreign(encoding) => format!("{subject} is {encoding}; {remedy}"),
            TextFault::Invalid { byte, offset, .. } => {
                format!("invalid UTF-8 (byte 0x{byte:02x} at offset {offset}); {remedy}")
            }
        }
    }
}

/// The text of `bytes` read from `source` (a file name or `<stdin>`).
pub fn decode_text(mut bytes: Vec<u8>, source: &str) -> Result<String, SceneError> {
    // Validated once, in place: the bytes become the String.
    let text = match foreign_encoding(&bytes) {
        Some(encoding) => Err(TextFault::Foreign(encoding)),
        None => {
            if bytes.starts_with(UTF8_BOM) {
                bytes.drain(..UTF8_BOM.len());
            }
            String::from_utf8(bytes)
                .map_err(|e| invalid_at(e.as_bytes(), e.utf8_error().valid_up_to()))
        }
    };
    let fault = match text {
        Ok(text) => return Ok(text),
        Err(fault) => fault,
    };
    let (line, column) = fault.position();
    Err(SceneError::Json {
        source_name: source.to_string(),
        line,
        column,
        message: fault.message("the file", "save it as UTF-8"),
    })
}

#[cfg(test)]
mod tests {
    use super::decode_text;

    #[test]
    fn a_utf8_byte_order_mark_is_skipped() {
        assert_eq!(decode_text(b"\xEF\xBB\xBF{}".to_vec(), "f").unwrap(), "{}");
    }

    #[test]
    fn utf16_and_utf32_are_named() {
        for (bytes, name) in [
            (&b"\xFF\xFE{\0}\0"[..], "UTF-16 (little-endian)"),
            (&b"\xFE\xFF\0{\0}"[..], "UTF-16 (big-endian)"),
            (&b"\xFF\xFE\0\0{\0\0\0"[..], "UTF-32 (little-endian)"),
            (&b"\0\0\xFE\xFF\0\0\0{"[..], "UTF-32 (big-endian)"),
        ] {
            let e = decode_text(bytes.to_vec(), "f.json")
                .unwrap_err()
                .to_string();
            assert_eq!(
                e,
                format!("f.json:1:1: the file is {name}; save it as UTF-8")
            );
        }
    }

    #[test]
    fn invalid_utf8_is_refused_at_its_first_bad_byte() {
        let e = decode_text(b"{\n  \"\xC3\xA9a\xFF\"".to_vec(), "<stdin>")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "<stdin>:2:6: invalid UTF-8 (byte 0xff at offset 8); save it as UTF-8"
        );
    }
}
