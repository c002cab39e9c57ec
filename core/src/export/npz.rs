//! NumPy `.npz` archives written as a stream: every array grows in its own scratch file
//! beside the destination while the data comes in (memory stays flat whatever the size),
//! and [`NpzWriter::finish`] assembles the ZIP (stored, ZIP64 for large arrays) atomically:
//! the destination is complete or untouched. `numpy.load` reads it.

use std::io::{self, Write};
use std::path::{Path, PathBuf};

use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, ZipWriter};

use super::{write_atomic_seekable, Scratch};
use crate::error::{Error, Result};

/// The element type of an array (little-endian).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dtype {
    /// `float64`.
    F64,
    /// `int64`.
    I64,
    /// `int32`.
    I32,
    /// `uint32`.
    U32,
    /// `bool` (one byte).
    Bool,
}

impl Dtype {
    fn descr(self) -> &'static str {
        match self {
            Dtype::F64 => "<f8",
            Dtype::I64 => "<i8",
            Dtype::I32 => "<i4",
            Dtype::U32 => "<u4",
            Dtype::Bool => "|b1",
        }
    }
}

struct Column {
    name: String,
    dtype: Dtype,
    /// Shape of one row (`[]` for a 1-D array, `[3]` for points).
    row: Vec<usize>,
    /// Elements written.
    items: u64,
    scratch: Scratch,
}

/// An archive under construction: named arrays, appended to in any order.
pub struct NpzWriter {
    dest: PathBuf,
    columns: Vec<Column>,
}

impl NpzWriter {
    /// An archive for `dest` with the arrays `(name, dtype, row shape)`. Errors:
    /// [`Error::Write`] when a scratch file cannot be made beside `dest`.
    pub fn new(dest: &Path, arrays: &[(&str, Dtype, &[usize])]) -> Result<NpzWriter> {
        super::remove_stale_temporaries(dest);
        let mut columns = Vec::with_capacity(arrays.len());
        for &(name, dtype, row) in arrays {
            columns.push(Column {
                name: name.to_string(),
                dtype,
                row: row.to_vec(),
                items: 0,
                scratch: Scratch::new(dest)?,
            });
        }
        Ok(NpzWriter { dest: dest.to_path_buf(), columns })
    }

    fn column(&mut self, k: usize, dtype: Dtype, items: usize) -> io::Result<&mut impl Write> {
        let column = self.columns.get_mut(k).ok_or_else(|| io::Error::other(format!("no array {k}")))?;
        if column.dtype != dtype {
            return Err(io::Error::other(format!(
                "array {} holds {:?}, not {dtype:?}",
                column.name, column.dtype
            )));
        }
        column.items += items as u64;
        Ok(column.scratch.writer())
    }

    /// Append to array `k` (a `float64` array).
    pub fn f64s(&mut self, k: usize, values: &[f64]) -> io::Result<()> {
        let out = self.column(k, Dtype::F64, values.len())?;
        values.iter().try_for_each(|v| out.write_all(&v.to_le_bytes()))
    }

    /// Append to array `k` (an `int64` array).
    pub fn i64s(&mut self, k: usize, values: &[i64]) -> io::Result<()> {
        let out = self.column(k, Dtype::I64, values.len())?;
        values.iter().try_for_each(|v| out.write_all(&v.to_le_bytes()))
    }

    /// Append to array `k` (an `int32` array).
    pub fn i32s(&mut self, k: usize, values: &[i32]) -> io::Result<()> {
        let out = self.column(k, Dtype::I32, values.len())?;
        values.iter().try_for_each(|v| out.write_all(&v.to_le_bytes()))
    }

    /// Append to array `k` (a `uint32` array).
    pub fn u32s(&mut self, k: usize, values: &[u32]) -> io::Result<()> {
        let out = self.column(k, Dtype::U32, values.len())?;
        values.iter().try_for_each(|v| out.write_all(&v.to_le_bytes()))
    }

    /// Append to array `k` (a `bool` array).
    pub fn bools(&mut self, k: usize, values: &[bool]) -> io::Result<()> {
        let out = self.column(k, Dtype::Bool, values.len())?;
        values.iter().try_for_each(|&v| out.write_all(&[v as u8]))
    }

    /// Write the archive to the destination (atomically) and remove the scratch files.
    /// Errors: [`Error::Write`]; [`Error::Input`] when an array's length is not a whole
    /// number of rows (a bug of the caller).
    pub fn finish(mut self) -> Result<()> {
        for c in &self.columns {
            let per_row = c.row.iter().product::<usize>().max(1) as u64;
            if c.items % per_row != 0 {
                return Err(Error::Input(format!(
                    "array {}: {} values are not whole rows of {per_row}",
                    c.name, c.items
                )));
            }
        }
        let dest = self.dest.clone();
        let columns = &mut self.columns;
        write_atomic_seekable(&dest, |out| {
            let mut zip = ZipWriter::new(out);
            let options =
                SimpleFileOptions::default().compression_method(CompressionMethod::Stored).large_file(true);
            for c in columns.iter_mut() {
                zip.start_file(format!("{}.npy", c.name), options).map_err(io::Error::other)?;
                zip.write_all(&npy_header(c))?;
                io::copy(&mut c.scratch.reader()?, &mut zip)?;
            }
            zip.finish().map_err(io::Error::other)?;
            Ok(())
        })
    }
}

/// The `.npy` (version 1.0) header of a column: magic, version, length, the dict padded with
/// spaces to a multiple of 64 bytes.
fn npy_header(c: &Column) -> Vec<u8> {
    let per_row = c.row.iter().product::<usize>().max(1) as u64;
    let rows = c.items / per_row;
    let mut shape = rows.to_string();
    if c.row.is_empty() {
        shape.push(',');
    }
    for d in &c.row {
        shape.push_str(&format!(", {d}"));
    }
    let mut dict =
        format!("{{'descr': '{}', 'fortran_order': False, 'shape': ({shape}), }}", c.dtype.descr());
    let pad = (64 - (10 + dict.len() + 1) % 64) % 64;
    dict.extend(std::iter::repeat_n(' ', pad));
    dict.push('\n');
    let mut header = b"\x93NUMPY\x01\x00".to_vec();
    header.extend_from_slice(&(dict.len() as u16).to_le_bytes());
    header.extend_from_slice(dict.as_bytes());
    header
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Read;

    #[test]
    fn arrays_come_back_with_their_shapes_and_values() {
        let dir = tempfile::tempdir().expect("temp dir");
        let dest = dir.path().join("a.npz");
        let mut npz =
            NpzWriter::new(&dest, &[("x", Dtype::F64, &[3]), ("n", Dtype::I64, &[])]).expect("scratch");
        npz.i64s(1, &[7, -2]).expect("write");
        npz.f64s(0, &[1.0, 2.0, 3.0, 4.5, 5.0, 6.0]).expect("write");
        npz.finish().expect("finish");
        let mut zip = zip::ZipArchive::new(std::fs::File::open(&dest).expect("open")).expect("zip");
        let mut x = Vec::new();
        zip.by_name("x.npy").expect("x").read_to_end(&mut x).expect("read");
        let header_len = u16::from_le_bytes([x[8], x[9]]) as usize;
        assert_eq!((10 + header_len) % 64, 0);
        let header = std::str::from_utf8(&x[10..10 + header_len]).expect("ascii");
        assert!(header.contains("'descr': '<f8'") && header.contains("'shape': (2, 3)"), "{header}");
        let values: Vec<f64> = x[10 + header_len..]
            .chunks(8)
            .map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes")))
            .collect();
        assert_eq!(values, [1.0, 2.0, 3.0, 4.5, 5.0, 6.0]);
        let mut n = Vec::new();
        zip.by_name("n.npy").expect("n").read_to_end(&mut n).expect("read");
        assert!(std::str::from_utf8(&n[10..74]).expect("ascii").contains("'shape': (2,)"));
        // No scratch file is left beside the archive.
        let names: Vec<_> =
            std::fs::read_dir(dir.path()).expect("dir").map(|e| e.expect("entry").file_name()).collect();
        assert_eq!(names, ["a.npz"]);
    }

    #[test]
    fn ragged_rows_are_refused_and_leave_nothing() {
        let dir = tempfile::tempdir().expect("temp dir");
        let dest = dir.path().join("b.npz");
        let mut npz = NpzWriter::new(&dest, &[("x", Dtype::F64, &[3])]).expect("scratch");
        npz.f64s(0, &[1.0, 2.0]).expect("write");
        assert!(matches!(npz.finish(), Err(Error::Input(m)) if m.contains("whole rows")));
        assert_eq!(std::fs::read_dir(dir.path()).expect("dir").count(), 0);
    }
}
