//! A channel's protobuf schema (an embedded `FileDescriptorSet`) turned into the column layout
//! the wire decoder fills.
//!
//! Only non-repeated scalar fields become columns; nested messages, `bytes` and repeated fields
//! are listed in [`Layout::skipped`] (Furrow's own messages have none). Column names are the
//! descriptor's field names, in declaration order, so a log written by another program with the
//! same schemas decodes the same way.

use crate::error::Error;
use prost::Message as _;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{DescriptorProto, FileDescriptorSet};

/// How one field's value is encoded on the wire and which column type holds it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// `double` (fixed 64-bit).
    Double,
    /// `float` (fixed 32-bit), widened to `f64`.
    Float,
    /// `int64` (varint, two's complement).
    Int64,
    /// `uint64` (varint).
    Uint64,
    /// `int32` and `enum` (varint, two's complement, truncated to 32 bits).
    Int32,
    /// `uint32` (varint).
    Uint32,
    /// `sint32` (zigzag varint).
    Sint32,
    /// `sint64` (zigzag varint).
    Sint64,
    /// `fixed64` (fixed 64-bit, unsigned).
    Fixed64,
    /// `sfixed64` (fixed 64-bit, signed).
    Sfixed64,
    /// `fixed32` (fixed 32-bit, unsigned).
    Fixed32,
    /// `sfixed32` (fixed 32-bit, signed).
    Sfixed32,
    /// `bool` (varint, non-zero is true).
    Bool,
    /// `string` (length-delimited UTF-8; invalid bytes replaced).
    String,
}

impl Kind {
    /// The protobuf wire type this kind is encoded with (0 varint, 1 i64, 2 len, 5 i32).
    pub fn wire_type(self) -> u8 {
        match self {
            Kind::Double | Kind::Fixed64 | Kind::Sfixed64 => 1,
            Kind::Float | Kind::Fixed32 | Kind::Sfixed32 => 5,
            Kind::String => 2,
            _ => 0,
        }
    }
}

/// One column: the field's name, number and kind.
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    pub name: String,
    pub number: u32,
    pub kind: Kind,
}

/// The decoded layout of one message type.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// Fully qualified message name, e.g. `furrow.PoseMsg`.
    pub message: String,
    /// The scalar fields, in declaration order.
    pub fields: Vec<Field>,
    /// Fields that are not decoded (nested, bytes, repeated), as `name (reason)`.
    pub skipped: Vec<String>,
}

/// Builds the layout of `message_name` from a serialized `FileDescriptorSet`.
///
/// Errors say what is wrong with the schema; the caller adds the file and channel.
pub fn layout(descriptor_set: &[u8], message_name: &str) -> Result<Layout, Error> {
    let set = FileDescriptorSet::decode(descriptor_set)
        .map_err(|e| Error::Decode(format!("schema is not a protobuf FileDescriptorSet ({e})")))?;
    let wanted = message_name.trim_start_matches('.');
    let mut found: Option<&DescriptorProto> = None;
    for file in &set.file {
        let pkg = file.package.as_deref().unwrap_or("");
        for m in &file.message_type {
            let name = m.name.as_deref().unwrap_or("");
            let full = if pkg.is_empty() {
                name.to_string()
            } else {
                format!("{pkg}.{name}")
            };
            if full == wanted {
                found = Some(m);
            }
        }
    }
    let m = found.ok_or_else(|| {
        Error::Decode(format!(
            "the schema's FileDescriptorSet does not define message `{wanted}`"
        ))
    })?;
    let mut fields = Vec::new();
    let mut skipped = Vec::new();
    for f in &m.field {
        let name = f.name.clone().unwrap_or_default();
        let number = f.number.unwrap_or(0);
        if number <= 0 {
            return Err(Error::Decode(format!(
                "field `{name}` has invalid number {number}"
            )));
        }
        if f.label() == Label::Repeated {
            skipped.push(format!("{name} (repeated)"));
            continue;
        }
        let kind = match f.r#type() {
            Type::Double => Kind::Double,
            Type::Float => Kind::Float,
            Type::Int64 => Kind::Int64,
            Type::Uint64 => Kind::Uint64,
            Type::Int32 | Type::Enum => Kind::Int32,
            Type::Uint32 => Kind::Uint32,
            Type::Sint32 => Kind::Sint32,
            Type::Sint64 => Kind::Sint64,
            Type::Fixed64 => Kind::Fixed64,
            Type::Sfixed64 => Kind::Sfixed64,
            Type::Fixed32 => Kind::Fixed32,
            Type::Sfixed32 => Kind::Sfixed32,
            Type::Bool => Kind::Bool,
            Type::String => Kind::String,
            Type::Bytes => {
                skipped.push(format!("{name} (bytes)"));
                continue;
            }
            Type::Message | Type::Group => {
                skipped.push(format!("{name} (nested message)"));
                continue;
            }
        };
        fields.push(Field {
            name,
            number: number as u32,
            kind,
        });
    }
    Ok(Layout {
        message: wanted.to_string(),
        fields,
        skipped,
    })
}
