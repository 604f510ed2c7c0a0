//! The string lengths inside an MCAP record, checked against the record before
//! `mcap::parse_record` reads it: that parser allocates a string of the 32-bit length it reads
//! (up to 4 GiB) before finding the record too short, so a flipped bit in a 300-byte metadata
//! record asked for 1.7 GB. Layouts from the MCAP specification; only strings matter
//! (schema and attachment data lengths are checked by the crate, maps and arrays grow as they
//! are read).

use mcap::records::op;

/// One field of a record's layout.
#[derive(Clone, Copy)]
enum F {
    /// A fixed-size field of this many bytes.
    Fixed(usize),
    /// A `u32` length and that many bytes of UTF-8.
    Str,
    /// A `u32` byte length and that many bytes of string pairs.
    StrMap,
    /// A `u32` byte length and entries of this size, read while fewer bytes than it have
    /// been (so a length that is no multiple of the size reads past it, as the parser does).
    Entries(usize),
}

fn layout(opcode: u8) -> &'static [F] {
    use F::*;
    match opcode {
        op::HEADER => &[Str, Str],
        op::SCHEMA => &[Fixed(2), Str, Str],
        op::CHANNEL => &[Fixed(4), Str, Str, StrMap],
        op::CHUNK => &[Fixed(28), Str],
        op::CHUNK_INDEX => &[Fixed(32), Entries(10), Fixed(8), Str],
        op::ATTACHMENT => &[Fixed(16), Str, Str],
        op::ATTACHMENT_INDEX => &[Fixed(40), Str, Str],
        op::METADATA => &[Str, StrMap],
        op::METADATA_INDEX => &[Fixed(16), Str],
        _ => &[],
    }
}

/// `Err((claimed, available))` for the first string longer than what is left of `body`. A
/// record too short for its fixed fields passes: the parser reports that without allocating.
pub fn check(opcode: u8, body: &[u8]) -> Result<(), (u64, u64)> {
    let mut pos = 0usize;
    let u32_at = |pos: usize| -> Option<u64> {
        let b = body.get(pos..pos.checked_add(4)?)?;
        Some(u64::from(u32::from_le_bytes(b.try_into().ok()?)))
    };
    let string = |pos: &mut usize| -> Result<bool, (u64, u64)> {
        let Some(len) = u32_at(*pos) else {
            return Ok(false);
        };
        let left = (body.len() - *pos - 4) as u64;
        if len > left {
            return Err((len, left));
        }
        *pos += 4 + len as usize;
        Ok(true)
    };
    for f in layout(opcode) {
        match *f {
            F::Fixed(n) => pos = pos.saturating_add(n),
            F::Str => {
                if !string(&mut pos)? {
                    return Ok(());
                }
            }
            F::Entries(size) => match u32_at(pos) {
                Some(len) => {
                    pos = pos
                        .saturating_add(4)
                        .saturating_add((len as usize).div_ceil(size) * size)
                }
                None => return Ok(()),
            },
            F::StrMap => {
                let Some(len) = u32_at(pos) else {
                    return Ok(());
                };
                pos += 4;
                let end = pos.saturating_add(len as usize);
                while pos < end {
                    if !string(&mut pos)? || !string(&mut pos)? {
                        return Ok(());
                    }
                }
            }
        }
        if pos > body.len() {
            return Ok(());
        }
    }
    Ok(())
}

/// `mcap::parse_record`, refusing an over-long string first; the error reads as the crate's.
pub fn parse_record(opcode: u8, body: &[u8]) -> Result<mcap::records::Record<'_>, String> {
    check(opcode, body).map_err(|(claimed, left)| {
        format!(
            "a string claims {claimed} bytes where the record has {left} left (record opcode \
             {opcode:#04x})"
        )
    })?;
    mcap::parse_record(opcode, body).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn metadata(name_len: u32, name: &[u8]) -> Vec<u8> {
        let mut b = name_len.to_le_bytes().to_vec();
        b.extend_from_slice(name);
        b.extend_from_slice(&0u32.to_le_bytes());
        b
    }

    /// The record the fuzz campaign found: a metadata name length of 1.7 GB in a short
    /// record is refused before anything is allocated for it.
    #[test]
    fn over_long_string_is_refused_before_parsing() {
        let ok = metadata(4, b"conf");
        assert!(check(op::METADATA, &ok).is_ok());
        assert!(matches!(
            mcap::parse_record(op::METADATA, &ok),
            Ok(mcap::records::Record::Metadata(_))
        ));
        let bad = metadata(1_768_320_623, b"conf");
        assert_eq!(check(op::METADATA, &bad), Err((1_768_320_623, 8)));
        let e = parse_record(op::METADATA, &bad).unwrap_err();
        assert!(e.contains("claims 1768320623 bytes"), "{e}");
        // Inside a map, and in a channel's topic.
        let mut map = metadata(4, b"conf");
        map.truncate(8);
        map.extend_from_slice(&12u32.to_le_bytes());
        map.extend_from_slice(&u32::MAX.to_le_bytes());
        map.extend_from_slice(b"abcdefgh");
        assert_eq!(check(op::METADATA, &map), Err((u32::MAX as u64, 8)));
        let mut ch = vec![1, 0, 1, 0];
        ch.extend_from_slice(&100u32.to_le_bytes());
        ch.extend_from_slice(b"/pose");
        assert_eq!(check(op::CHANNEL, &ch), Err((100, 5)));
        // A chunk's compression (a chunk inside a chunk reaches the parser).
        let mut chunk = vec![0; 28];
        chunk.extend_from_slice(&0x6600_0000u32.to_le_bytes());
        chunk.extend_from_slice(b"zstd");
        assert_eq!(check(op::CHUNK, &chunk), Err((0x6600_0000, 4)));
        // A chunk index whose offsets map is no whole number of entries: the parser reads the
        // whole entry, so the compression's length is where the walk looks for it.
        let mut index = vec![0; 32];
        index.extend_from_slice(&5u32.to_le_bytes());
        index.extend_from_slice(&[0; 10 + 8]);
        index.extend_from_slice(&u32::MAX.to_le_bytes());
        assert_eq!(check(op::CHUNK_INDEX, &index), Err((u32::MAX as u64, 0)));
        // Too short for its fixed fields: left to the parser, which allocates nothing.
        assert!(check(op::CHUNK_INDEX, &[0; 10]).is_ok());
    }
}
