//! Growable typed columns, one per schema field, turned into a polars `DataFrame` at the end.

use super::schema::{Field, Kind, Layout};
use polars::prelude::{
    Column, DataFrame, Float64Chunked, Int32Chunked, Int64Chunked, IntoColumn, PlSmallStr,
    PolarsResult, UInt32Chunked, UInt64Chunked,
};

/// The values of one column so far.
#[derive(Debug, Clone)]
pub enum Values {
    F64(Vec<f64>),
    I64(Vec<i64>),
    U64(Vec<u64>),
    I32(Vec<i32>),
    U32(Vec<u32>),
    Bool(Vec<bool>),
    Str(Vec<String>),
}

impl Values {
    /// An empty column for a field of `kind`.
    pub fn for_kind(kind: Kind) -> Values {
        match kind {
            Kind::Double | Kind::Float => Values::F64(Vec::new()),
            Kind::Int64 | Kind::Sint64 | Kind::Sfixed64 => Values::I64(Vec::new()),
            Kind::Uint64 | Kind::Fixed64 => Values::U64(Vec::new()),
            Kind::Int32 | Kind::Sint32 | Kind::Sfixed32 => Values::I32(Vec::new()),
            Kind::Uint32 | Kind::Fixed32 => Values::U32(Vec::new()),
            Kind::Bool => Values::Bool(Vec::new()),
            Kind::String => Values::Str(Vec::new()),
        }
    }

    /// Appends the protobuf default (0, false, ""): proto3 omits default values on the wire.
    #[inline]
    pub fn push_default(&mut self) {
        match self {
            Values::F64(v) => v.push(0.0),
            Values::I64(v) => v.push(0),
            Values::U64(v) => v.push(0),
            Values::I32(v) => v.push(0),
            Values::U32(v) => v.push(0),
            Values::Bool(v) => v.push(false),
            Values::Str(v) => v.push(String::new()),
        }
    }

    fn shrink(&mut self) {
        match self {
            Values::F64(v) => v.shrink_to_fit(),
            Values::I64(v) => v.shrink_to_fit(),
            Values::U64(v) => v.shrink_to_fit(),
            Values::I32(v) => v.shrink_to_fit(),
            Values::U32(v) => v.shrink_to_fit(),
            Values::Bool(v) => v.shrink_to_fit(),
            Values::Str(v) => v.shrink_to_fit(),
        }
    }

    /// Drops values beyond `n` (a message that failed to decode half-way).
    pub fn truncate(&mut self, n: usize) {
        match self {
            Values::F64(v) => v.truncate(n),
            Values::I64(v) => v.truncate(n),
            Values::U64(v) => v.truncate(n),
            Values::I32(v) => v.truncate(n),
            Values::U32(v) => v.truncate(n),
            Values::Bool(v) => v.truncate(n),
            Values::Str(v) => v.truncate(n),
        }
    }

    /// Reorders the values by `order` (indices into the current values).
    pub fn permute(&mut self, order: &[usize]) {
        fn p<T: Clone>(v: &mut Vec<T>, order: &[usize]) {
            *v = order.iter().map(|&i| v[i].clone()).collect();
        }
        match self {
            Values::F64(v) => p(v, order),
            Values::I64(v) => p(v, order),
            Values::U64(v) => p(v, order),
            Values::I32(v) => p(v, order),
            Values::U32(v) => p(v, order),
            Values::Bool(v) => p(v, order),
            Values::Str(v) => p(v, order),
        }
    }

    /// The column, taking the numbers' buffers as they are (`Column::new` of a `Vec` would
    /// copy them), without their spare capacity.
    fn into_column(mut self, name: &str) -> Column {
        self.shrink();
        let name: PlSmallStr = name.into();
        match self {
            Values::F64(v) => Float64Chunked::from_vec(name, v).into_column(),
            Values::I64(v) => Int64Chunked::from_vec(name, v).into_column(),
            Values::U64(v) => UInt64Chunked::from_vec(name, v).into_column(),
            Values::I32(v) => Int32Chunked::from_vec(name, v).into_column(),
            Values::U32(v) => UInt32Chunked::from_vec(name, v).into_column(),
            Values::Bool(v) => Column::new(name, v),
            Values::Str(v) => Column::new(name, v),
        }
    }
}

/// The table of one channel while it is being read: `log_time` (ns) plus one column per field.
#[derive(Debug, Clone)]
pub struct Table {
    pub log_time: Vec<u64>,
    pub columns: Vec<Values>,
}

/// Name of the column holding each message's MCAP log time (ns since the Unix epoch). A schema
/// field of the same name is renamed `<name>_field`.
pub const LOG_TIME: &str = "log_time";

impl Table {
    /// An empty table for `layout`.
    pub fn new(layout: &Layout) -> Table {
        Table {
            log_time: Vec::new(),
            columns: layout
                .fields
                .iter()
                .map(|f| Values::for_kind(f.kind))
                .collect(),
        }
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.log_time.len()
    }

    /// True when no message was read.
    pub fn is_empty(&self) -> bool {
        self.log_time.is_empty()
    }

    /// Keeps the first `n` rows.
    pub fn truncate(&mut self, n: usize) {
        self.log_time.truncate(n);
        for c in &mut self.columns {
            c.truncate(n);
        }
    }

    /// Sorts rows by log time, stably (file order among equal times); a no-op for a log written
    /// in time order, as MCAP writers normally do.
    pub fn sort_by_time(&mut self) {
        if self.log_time.windows(2).all(|w| w[0] <= w[1]) {
            return;
        }
        let mut order: Vec<usize> = (0..self.len()).collect();
        order.sort_by_key(|&i| self.log_time[i]);
        self.log_time = order.iter().map(|&i| self.log_time[i]).collect();
        for c in &mut self.columns {
            c.permute(&order);
        }
    }

    /// The polars `DataFrame`: `log_time` first, then the fields in declaration order.
    pub fn into_frame(self, layout: &Layout) -> PolarsResult<DataFrame> {
        let height = self.len();
        let mut cols = Vec::with_capacity(self.columns.len() + 1);
        cols.push(Values::U64(self.log_time).into_column(LOG_TIME));
        for (v, f) in self.columns.into_iter().zip(&layout.fields) {
            cols.push(v.into_column(&column_name(f)));
        }
        DataFrame::new(height, cols)
    }
}

/// The column of `field` in a channel's frame: its name, unless that is [`LOG_TIME`].
pub fn column_name(field: &Field) -> String {
    if field.name == LOG_TIME {
        format!("{}_field", field.name)
    } else {
        field.name.clone()
    }
}
