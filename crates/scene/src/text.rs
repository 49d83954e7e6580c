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

/// The text of `bytes` read from `source` (a file name or `<stdin>`).
pub fn decode_text(bytes: Vec<u8>, source: &str) -> Result<String, SceneError> {
    if let Some(encoding) = foreign_encoding(&bytes) {
        return Err(SceneError::Json {
            source_name: source.to_string(),
            line: 1,
            column: 1,
            message: format!("the file is {encoding}; save it as UTF-8"),
        });
    }
    let mut bytes = bytes;
    if bytes.starts_with(&[0xEF, 0xBB, 0xBF]) {
        bytes.drain(..3);
    }
    String::from_utf8(bytes).map_err(|e| {
        let valid = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = valid.iter().filter(|&&b| b == b'\n').count() + 1;
        let line_start = valid.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
        let column = String::from_utf8_lossy(&valid[line_start..])
            .chars()
            .count()
            + 1;
        SceneError::Json {
            source_name: source.to_string(),
            line,
            column,
            message: format!(
                "invalid UTF-8 (byte 0x{:02x} at offset {}); save the file as UTF-8",
                e.as_bytes()[valid.len()],
                valid.len()
            ),
        }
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
            "<stdin>:2:6: invalid UTF-8 (byte 0xff at offset 8); save the file as UTF-8"
        );
    }
}
