//! A query's result as CSV (Polars' writer) or as JSON rows (one object per row).

use polars::prelude::*;
use serde_json::{Map, Number, Value};
use std::io::Write;

/// Writes the result as CSV with a header row.
pub fn write_csv<W: Write>(df: &DataFrame, out: W) -> PolarsResult<()> {
    let mut df = df.clone();
    CsvWriter::new(out).include_header(true).finish(&mut df)
}

/// The result as a JSON array of row objects; nulls and non-finite floats are `null`, types
/// other than numbers, booleans and strings are written as their text.
pub fn to_json_rows(df: &DataFrame) -> PolarsResult<Value> {
    let n = df.height();
    let mut rows: Vec<Map<String, Value>> = (0..n).map(|_| Map::new()).collect();
    for col in df.columns() {
        let name = col.name().to_string();
        let values = column_values(col)?;
        for (row, v) in rows.iter_mut().zip(values) {
            row.insert(name.clone(), v);
        }
    }
    Ok(Value::Array(rows.into_iter().map(Value::Object).collect()))
}

fn column_values(col: &Column) -> PolarsResult<Vec<Value>> {
    let dtype = col.dtype();
    Ok(if dtype.is_float() {
        let c = col.cast(&DataType::Float64)?;
        c.f64()?
            .iter()
            .map(|v| {
                v.and_then(Number::from_f64)
                    .map_or(Value::Null, Value::Number)
            })
            .collect()
    } else if dtype.is_unsigned_integer() {
        let c = col.cast(&DataType::UInt64)?;
        c.u64()?
            .iter()
            .map(|v| v.map_or(Value::Null, |x| Value::Number(x.into())))
            .collect()
    } else if dtype.is_integer() {
        let c = col.cast(&DataType::Int64)?;
        c.i64()?
            .iter()
            .map(|v| v.map_or(Value::Null, |x| Value::Number(x.into())))
            .collect()
    } else if dtype.is_bool() {
        col.bool()?
            .iter()
            .map(|v| v.map_or(Value::Null, Value::Bool))
            .collect()
    } else {
        let c = col.cast(&DataType::String)?;
        c.str()?
            .iter()
            .map(|v| v.map_or(Value::Null, |s| Value::String(s.to_string())))
            .collect()
    })
}
