//! Schemas of Furrow's own messages: the `foxglove::Encode` derive's descriptors, moved into
//! the `furrow` protobuf package so every log names them `furrow.PoseMsg`, ….

use foxglove::Encode;
use prost::Message as _;

use crate::error::Error;
use crate::records::PACKAGE;

/// Moves a derive-generated schema (`posemsg.PoseMsg` in file `posemsg.proto`) into the
/// `furrow` package: `furrow.PoseMsg`.
pub fn rename_package(name: &str, data: &[u8]) -> Result<(String, Vec<u8>), Error> {
    let mut set = prost_types::FileDescriptorSet::decode(data).map_err(|e| Error::Schema {
        what: name.to_string(),
        detail: format!("the derived schema is not a FileDescriptorSet: {e}"),
    })?;
    let short = name.rsplit('.').next().unwrap_or(name).to_string();
    for file in &mut set.file {
        let old = file.package.clone().unwrap_or_default();
        file.package = Some(PACKAGE.to_string());
        file.name = Some(format!(
            "{PACKAGE}/{}.proto",
            file.name
                .as_deref()
                .unwrap_or(&short)
                .trim_end_matches(".proto")
        ));
        for m in &mut file.message_type {
            for f in &mut m.field {
                if let Some(t) = &mut f.type_name {
                    *t = t.replace(&format!(".{old}."), &format!(".{PACKAGE}."));
                }
            }
        }
    }
    Ok((format!("{PACKAGE}.{short}"), set.encode_to_vec()))
}

/// The schema a channel of `T` carries in the log, and in the live view: (name, encoding,
/// data). Foxglove's own well-known types keep their names; Furrow's are renamed into the
/// `furrow` package ([`rename_package`]).
pub fn schema_of<T: Encode>(topic: &str) -> Result<(String, String, Vec<u8>), Error> {
    let schema = T::get_schema().ok_or_else(|| Error::Schema {
        what: topic.to_string(),
        detail: "the message type has no schema".into(),
    })?;
    let (name, data) = if schema.name.starts_with("foxglove.") {
        (schema.name.clone(), schema.data.to_vec())
    } else {
        rename_package(&schema.name, &schema.data)?
    };
    Ok((name, schema.encoding.clone(), data))
}
