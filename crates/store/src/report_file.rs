//! `report.h5`: the report's table, one dataset per column (linked from `campaign.h5` as `report`).

use super::{put_str, put_strings, write_atomically, Result, Store};

/// A column of the report, typed as it is stored.
#[derive(Clone, Debug, PartialEq)]
pub enum Column {
    /// `f64` (`NaN` where a row has no value).
    Numbers(Vec<f64>),
    /// Variable-length UTF-8 (empty where a row has no value).
    Text(Vec<String>),
    /// Stored as `u8` 0/1 (h5py reads numbers; `.astype(bool)` for flags).
    Flags(Vec<bool>),
    /// Whole numbers (group numbers), stored as `u64`.
    Counts(Vec<u64>),
}

impl Store {
    /// Write `report.h5`: one dataset per column, in the group `/report` of `campaign.h5` through its link.
    pub fn write_report(&self, columns: &[(String, Column)]) -> Result<()> {
        write_atomically(&self.root.join("report.h5"), |f| {
            put_str(f, "description", "rodpack campaign report: cost and error of every finished job (schemas/results.md)")?;
            for (name, col) in columns {
                let name = name.as_str();
                match col {
                    Column::Numbers(v) => {
                        f.new_dataset_builder().with_data(v.as_slice()).create(name)?;
                    }
                    Column::Text(v) => put_strings(f, name, v.iter().map(String::as_str))?,
                    Column::Flags(v) => {
                        let v: Vec<u8> = v.iter().map(|&b| b as u8).collect();
                        f.new_dataset_builder().with_data(v.as_slice()).create(name)?;
                    }
                    Column::Counts(v) => {
                        f.new_dataset_builder().with_data(v.as_slice()).create(name)?;
                    }
                }
            }
            Ok(())
        })
    }
}
