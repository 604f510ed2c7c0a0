//! A protobuf wire-format decoder for flat messages, driven by a [`Layout`].
//!
//! Each message appends one row: every column first gets the proto3 default, then each field
//! found on the wire overwrites it (the last occurrence wins, as in protobuf). Unknown field
//! numbers are skipped by wire type, so newer writers with extra fields still decode.
//!
//! Wire format (protobuf encoding spec): a key varint `number << 3 | wire_type`, then a varint
//! (type 0), 8 little-endian bytes (1), a varint length and that many bytes (2), or 4 bytes (5).
//! `sint` values are zigzag-coded: `(n >> 1) ^ −(n & 1)`.

use super::columns::{Table, Values};
use super::schema::{Kind, Layout};
use crate::error::Error;
use std::collections::HashMap;

/// Field number → column index, dense for the small numbers schemas normally use.
pub struct Lookup {
    dense: Vec<Option<usize>>,
    sparse: HashMap<u32, usize>,
}

const DENSE_LIMIT: u32 = 1024;

impl Lookup {
    /// The lookup of `layout`'s fields.
    pub fn new(layout: &Layout) -> Lookup {
        let mut dense = Vec::new();
        let mut sparse = HashMap::new();
        for (i, f) in layout.fields.iter().enumerate() {
            if f.number < DENSE_LIMIT {
                let n = f.number as usize;
                if dense.len() <= n {
                    dense.resize(n + 1, None);
                }
                dense[n] = Some(i);
            } else {
                sparse.insert(f.number, i);
            }
        }
        Lookup { dense, sparse }
    }

    #[inline]
    fn get(&self, number: u32) -> Option<usize> {
        if number < DENSE_LIMIT {
            self.dense.get(number as usize).copied().flatten()
        } else {
            self.sparse.get(&number).copied()
        }
    }
}

#[inline]
fn varint(buf: &[u8], pos: &mut usize) -> Result<u64, Error> {
    let mut out = 0u64;
    for shift in (0..64).step_by(7) {
        let b = *buf.get(*pos).ok_or_else(|| {
            Error::Decode(format!(
                "varint runs past the end of the message at byte {}",
                *pos
            ))
        })?;
        *pos += 1;
        out |= u64::from(b & 0x7f) << shift;
        if b & 0x80 == 0 {
            return Ok(out);
        }
    }
    Err(Error::Decode(format!(
        "varint longer than 10 bytes ending at byte {}",
        *pos
    )))
}

#[inline]
fn fixed<const N: usize>(buf: &[u8], pos: &mut usize) -> Result<[u8; N], Error> {
    let end = pos
        .checked_add(N)
        .filter(|&e| e <= buf.len())
        .ok_or_else(|| {
            Error::Decode(format!(
                "{N}-byte value at byte {} runs past the end of the message",
                *pos
            ))
        })?;
    let mut a = [0u8; N];
    a.copy_from_slice(&buf[*pos..end]);
    *pos = end;
    Ok(a)
}

/// Decodes one message into a new row of `table`. On error the table is left as it was and the
/// message says which field and byte.
pub fn decode_row(
    layout: &Layout,
    lookup: &Lookup,
    table: &mut Table,
    log_time: u64,
    buf: &[u8],
) -> Result<(), Error> {
    let n = table.len();
    for c in &mut table.columns {
        c.push_default();
    }
    table.log_time.push(log_time);
    match decode_fields(layout, lookup, table, buf) {
        Ok(()) => Ok(()),
        Err(e) => {
            table.truncate(n);
            Err(e)
        }
    }
}

fn decode_fields(
    layout: &Layout,
    lookup: &Lookup,
    table: &mut Table,
    buf: &[u8],
) -> Result<(), Error> {
    let mut pos = 0usize;
    while pos < buf.len() {
        let key = varint(buf, &mut pos)?;
        let wire = (key & 7) as u8;
        let number = key >> 3;
        if number == 0 || number > u64::from(u32::MAX >> 3) {
            return Err(Error::Decode(format!(
                "invalid field number {number} at byte {pos}"
            )));
        }
        let col = lookup.get(number as u32);
        let Some(i) = col else {
            skip(buf, &mut pos, wire, number)?;
            continue;
        };
        let f = &layout.fields[i];
        if wire != f.kind.wire_type() {
            return Err(Error::Decode(format!(
                "field `{}` (number {number}) has wire type {wire}, but the schema's type needs {}",
                f.name,
                f.kind.wire_type()
            )));
        }
        set(&mut table.columns[i], f.kind, buf, &mut pos)
            .map_err(|e| e.within(format!("field `{}`", f.name)))?;
    }
    Ok(())
}

fn skip(buf: &[u8], pos: &mut usize, wire: u8, number: u64) -> Result<(), Error> {
    match wire {
        0 => {
            varint(buf, pos)?;
        }
        1 => {
            fixed::<8>(buf, pos)?;
        }
        5 => {
            fixed::<4>(buf, pos)?;
        }
        2 => {
            let len = varint(buf, pos)?;
            let end = usize::try_from(len)
                .ok()
                .and_then(|l| pos.checked_add(l))
                .filter(|&e| e <= buf.len())
                .ok_or_else(|| {
                    Error::Decode(format!(
                        "field number {number}: length {len} runs past the end"
                    ))
                })?;
            *pos = end;
        }
        w => {
            return Err(Error::Decode(format!(
                "field number {number} has unsupported wire type {w}"
            )))
        }
    }
    Ok(())
}

#[inline]
fn set(col: &mut Values, kind: Kind, buf: &[u8], pos: &mut usize) -> Result<(), Error> {
    macro_rules! last {
        ($v:expr, $x:expr) => {
            if let Some(l) = $v.last_mut() {
                *l = $x;
            }
        };
    }
    let zigzag = |n: u64| ((n >> 1) as i64) ^ -((n & 1) as i64);
    match (kind, col) {
        (Kind::Double, Values::F64(v)) => last!(v, f64::from_le_bytes(fixed::<8>(buf, pos)?)),
        (Kind::Float, Values::F64(v)) => {
            last!(v, f64::from(f32::from_le_bytes(fixed::<4>(buf, pos)?)))
        }
        (Kind::Int64, Values::I64(v)) => last!(v, varint(buf, pos)? as i64),
        (Kind::Sint64, Values::I64(v)) => last!(v, zigzag(varint(buf, pos)?)),
        (Kind::Sfixed64, Values::I64(v)) => last!(v, i64::from_le_bytes(fixed::<8>(buf, pos)?)),
        (Kind::Uint64, Values::U64(v)) => last!(v, varint(buf, pos)?),
        (Kind::Fixed64, Values::U64(v)) => last!(v, u64::from_le_bytes(fixed::<8>(buf, pos)?)),
        (Kind::Int32, Values::I32(v)) => last!(v, varint(buf, pos)? as i32),
        (Kind::Sint32, Values::I32(v)) => last!(v, zigzag(varint(buf, pos)?) as i32),
        (Kind::Sfixed32, Values::I32(v)) => last!(v, i32::from_le_bytes(fixed::<4>(buf, pos)?)),
        (Kind::Uint32, Values::U32(v)) => last!(v, varint(buf, pos)? as u32),
        (Kind::Fixed32, Values::U32(v)) => last!(v, u32::from_le_bytes(fixed::<4>(buf, pos)?)),
        (Kind::Bool, Values::Bool(v)) => last!(v, varint(buf, pos)? != 0),
        (Kind::String, Values::Str(v)) => {
            let len = varint(buf, pos)?;
            let end = usize::try_from(len)
                .ok()
                .and_then(|l| pos.checked_add(l))
                .filter(|&e| e <= buf.len())
                .ok_or_else(|| {
                    Error::Decode(format!(
                        "string length {len} runs past the end of the message"
                    ))
                })?;
            last!(v, String::from_utf8_lossy(&buf[*pos..end]).into_owned());
            *pos = end;
        }
        (k, _) => {
            return Err(Error::Decode(format!(
                "internal: column type does not match {k:?}"
            )))
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::read::schema::Field;

    fn layout() -> Layout {
        Layout {
            message: "t.M".into(),
            fields: vec![
                Field {
                    name: "a".into(),
                    number: 1,
                    kind: Kind::Uint64,
                },
                Field {
                    name: "b".into(),
                    number: 2,
                    kind: Kind::Double,
                },
                Field {
                    name: "c".into(),
                    number: 3,
                    kind: Kind::Sint32,
                },
                Field {
                    name: "d".into(),
                    number: 4,
                    kind: Kind::Bool,
                },
            ],
            skipped: vec![],
        }
    }

    #[test]
    fn decodes_hand_encoded_bytes_with_defaults_and_unknown_fields() {
        let l = layout();
        let lk = Lookup::new(&l);
        let mut t = Table::new(&l);
        // a = 300 (varint ac 02), b = 1.5, c = -3 (zigzag 5), unknown field 9 (varint 7).
        let mut m = vec![0x08, 0xac, 0x02, 0x11];
        m.extend_from_slice(&1.5f64.to_le_bytes());
        m.extend_from_slice(&[0x18, 0x05, 0x48, 0x07]);
        decode_row(&l, &lk, &mut t, 42, &m).unwrap();
        // An empty message is all defaults (proto3 omits them).
        decode_row(&l, &lk, &mut t, 43, &[]).unwrap();
        let Values::U64(a) = &t.columns[0] else {
            panic!()
        };
        let Values::F64(b) = &t.columns[1] else {
            panic!()
        };
        let Values::I32(c) = &t.columns[2] else {
            panic!()
        };
        let Values::Bool(d) = &t.columns[3] else {
            panic!()
        };
        assert_eq!(
            (a.as_slice(), b.as_slice(), c.as_slice()),
            (&[300, 0][..], &[1.5, 0.0][..], &[-3, 0][..])
        );
        assert_eq!(d, &[false, false]);
        assert_eq!(t.log_time, [42, 43]);
    }

    #[test]
    fn malformed_messages_are_errors_and_leave_the_table_unchanged() {
        let l = layout();
        let lk = Lookup::new(&l);
        let mut t = Table::new(&l);
        for bad in [
            &[0x08, 0xff][..],
            &[0x11, 1, 2, 3],
            &[0x08 | 1, 0, 0],
            &[0x0f],
            &[0x00],
        ] {
            assert!(decode_row(&l, &lk, &mut t, 1, bad).is_err(), "{bad:?}");
            assert_eq!(t.len(), 0);
            assert!(t
                .columns
                .iter()
                .all(|c| matches!(c, Values::U64(v) if v.is_empty())
                    || matches!(c, Values::F64(v) if v.is_empty())
                    || matches!(c, Values::I32(v) if v.is_empty())
                    || matches!(c, Values::Bool(v) if v.is_empty())));
        }
    }
}
