//! Writing the outputs of identify, replay and tune: one place for the errors that name the
//! file.

use crate::error::Error;
use serde::Serialize;
use std::path::Path;

/// Writes `text` to `dir/name`.
pub fn write_text(dir: &Path, name: &str, text: &str) -> Result<(), Error> {
    let p = dir.join(name);
    std::fs::write(&p, text)
        .map_err(|e| Error::Output(format!("cannot write {}: {e}", p.display())))
}

/// `v` as pretty JSON with a final newline.
pub fn json<T: Serialize + ?Sized>(v: &T) -> Result<String, Error> {
    serde_json::to_string_pretty(v)
        .map(|s| s + "\n")
        .map_err(|e| Error::Output(format!("cannot encode JSON: {e}")))
}

/// Writes `v` as pretty JSON to `dir/name`.
pub fn write_json<T: Serialize + ?Sized>(dir: &Path, name: &str, v: &T) -> Result<(), Error> {
    write_text(dir, name, &json(v)?)
}
