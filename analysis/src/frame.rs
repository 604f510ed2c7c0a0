//! Typed access to the columns of a channel's table, with errors that name the channel and
//! field.

use crate::error::Error;
use polars::prelude::{DataFrame, DataType};

/// Column `field` of channel `topic` as `f64` (integer columns are converted).
pub fn f64s(df: &DataFrame, topic: &str, field: &str) -> Result<Vec<f64>, Error> {
    let c = column(df, topic, field)?;
    let s = c.cast(&DataType::Float64).map_err(|e| {
        Error::Log(format!(
            "channel {topic}: field `{field}` is not numeric ({e})"
        ))
    })?;
    let ca = s
        .f64()
        .map_err(|e| Error::Log(format!("channel {topic}: field `{field}`: {e}")))?;
    Ok(ca.iter().map(|v| v.unwrap_or(f64::NAN)).collect())
}

/// Column `field` of channel `topic` as `u64` (the `log_time` column, nanosecond stamps).
pub fn u64s(df: &DataFrame, topic: &str, field: &str) -> Result<Vec<u64>, Error> {
    let c = column(df, topic, field)?;
    let ca = c.u64().map_err(|_| {
        Error::Log(format!(
            "channel {topic}: field `{field}` has type {}, expected uint64",
            c.dtype()
        ))
    })?;
    Ok(ca.iter().map(|v| v.unwrap_or(0)).collect())
}

/// Column `field` of channel `topic` as `bool` (numbers: non-zero is true).
pub fn bools(df: &DataFrame, topic: &str, field: &str) -> Result<Vec<bool>, Error> {
    let c = column(df, topic, field)?;
    if let Ok(ca) = c.bool() {
        return Ok(ca.iter().map(|v| v.unwrap_or(false)).collect());
    }
    Ok(f64s(df, topic, field)?
        .into_iter()
        .map(|v| v != 0.0)
        .collect())
}

fn column<'a>(
    df: &'a DataFrame,
    topic: &str,
    field: &str,
) -> Result<&'a polars::prelude::Column, Error> {
    df.column(field).map_err(|_| {
        let names: Vec<String> = df
            .get_column_names()
            .iter()
            .map(|s| s.to_string())
            .collect();
        Error::Log(format!(
            "channel {topic} has no field `{field}` (its fields: {}); the log's schema is not \
             Furrow's",
            names.join(", ")
        ))
    })
}
