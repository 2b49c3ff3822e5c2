//! A structural check of PNG files before they reach the decoder: the chunk layout, the
//! header and the palette, which the `png` crate trusts (a palette whose length is not a
//! multiple of 3 panics inside it). Pixel data and checksums are left to the decoder.

/// The eight bytes every PNG file starts with.
pub const SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a];

/// Checks the chunk structure of the PNG file `bytes` (which start with [`SIGNATURE`]);
/// `Err` says what is wrong.
pub fn check(bytes: &[u8]) -> Result<(), String> {
    let mut at = SIGNATURE.len();
    let mut index = 0usize;
    let mut colour_type = None;
    let mut palette_entries = None;
    loop {
        let Some(head) = bytes.get(at..at + 8) else {
            return Err("truncated: the file ends before its IEND chunk".into());
        };
        let len = u32::from_be_bytes([head[0], head[1], head[2], head[3]]) as usize;
        let kind = [head[4], head[5], head[6], head[7]];
        let name = String::from_utf8_lossy(&kind).into_owned();
        if len > i32::MAX as usize || at + 12 + len > bytes.len() {
            return Err(format!(
                "chunk `{name}` claims {len} bytes, past the end of the file"
            ));
        }
        let data = &bytes[at + 8..at + 8 + len];
        match &kind {
            b"IHDR" => {
                if index != 0 || len != 13 {
                    return Err("the IHDR header chunk must come first and hold 13 bytes".into());
                }
                colour_type = Some(data[9]);
            }
            _ if index == 0 => return Err(format!("the first chunk is `{name}`, not IHDR")),
            b"PLTE" => {
                if len == 0 || !len.is_multiple_of(3) || len > 3 * 256 {
                    return Err(format!(
                        "the palette (PLTE) holds {len} bytes: it must be 1 to 256 RGB \
                         triples (a multiple of 3)"
                    ));
                }
                palette_entries = Some(len / 3);
            }
            b"tRNS" if colour_type == Some(3) => match palette_entries {
                Some(n) if len <= n => {}
                Some(n) => {
                    return Err(format!(
                        "the transparency chunk (tRNS) has {len} entries for a palette of {n}"
                    ));
                }
                None => return Err("the transparency chunk (tRNS) comes before the palette".into()),
            },
            b"IDAT" if colour_type == Some(3) && palette_entries.is_none() => {
                return Err("a palette picture without a palette (PLTE) chunk".into());
            }
            b"IEND" => return Ok(()),
            _ => {}
        }
        at += 12 + len;
        index += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use testkit::palette_png;

    #[test]
    fn a_palette_of_whole_triples_passes_and_a_ragged_one_is_named() {
        assert_eq!(check(&palette_png(&[255, 0, 0])), Ok(()));
        let e = check(&palette_png(&[255, 0, 0, 7])).unwrap_err();
        assert!(e.contains("PLTE") && e.contains("4 bytes"), "{e}");
        let mut truncated = palette_png(&[255, 0, 0]);
        truncated.truncate(40);
        assert!(check(&truncated).is_err());
    }
}
