//! NumPy `.npz` archives written as a stream: every array grows in its own scratch file
//! beside the destination while the data comes in (memory stays flat whatever the size),
//! and [`NpzWriter::finish`] assembles the ZIP (entries stored, ZIP64 sizes) atomically: the
//! destination is complete or untouched. `numpy.load` reads it. Each byte of the data is
//! written by this process once: the archive takes the scratch files by a file-to-file copy
//! in the kernel.

use std::io::{self, Read, Write};
use std::path::{Path, PathBuf};

use super::{write_atomic_seekable, Scratch};
use crate::error::{Error, Result};
use crate::job::Control;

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
    /// Bytes per element.
    fn size(self) -> u64 {
        match self {
            Dtype::F64 | Dtype::I64 => 8,
            Dtype::I32 | Dtype::U32 => 4,
            Dtype::Bool => 1,
        }
    }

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
    /// CRC-32 of the bytes written (the ZIP entry's checksum, with the header's combined in).
    crc: crc32fast::Hasher,
    /// The little-endian bytes of one append, reused.
    bytes: Vec<u8>,
    scratch: Scratch,
}

/// An archive under construction: named arrays, appended to in any order.
pub struct NpzWriter {
    dest: PathBuf,
    columns: Vec<Column>,
}

/// The longest array name: a ZIP entry's name (the array's name and `.npy`) has a 16-bit
/// length.
pub const MAX_NAME: usize = u16::MAX as usize - 4;

/// Values converted to bytes at a time by an append (memory stays flat for a large slice).
const APPEND_PIECE: usize = 8192;

/// Bytes moved from a scratch file into the archive per system call (between two looks at
/// the interrupt flag).
const COPY_CHUNK: u64 = 1 << 26;

impl NpzWriter {
    /// An archive for `dest` with the arrays `(name, dtype, row shape)`. Errors:
    /// [`Error::Input`] for an empty, too long (over [`MAX_NAME`] bytes) or repeated name;
    /// [`Error::Write`] when a scratch file cannot be made beside `dest`.
    pub fn new(dest: &Path, arrays: &[(&str, Dtype, &[usize])]) -> Result<NpzWriter> {
        for (k, &(name, _, _)) in arrays.iter().enumerate() {
            if name.is_empty() || name.len() > MAX_NAME {
                return Err(Error::Input(format!(
                    "array name {:?}: give 1 to {MAX_NAME} bytes",
                    name.chars().take(40).collect::<String>()
                )));
            }
            if arrays[..k].iter().any(|a| a.0 == name) {
                return Err(Error::Input(format!("array name {name:?} is given twice")));
            }
        }
        super::remove_stale_temporaries(dest);
        let mut columns = Vec::with_capacity(arrays.len());
        for &(name, dtype, row) in arrays {
            columns.push(Column {
                name: name.to_string(),
                dtype,
                row: row.to_vec(),
                items: 0,
                crc: crc32fast::Hasher::new(),
                bytes: Vec::new(),
                scratch: Scratch::new(dest)?,
            });
        }
        Ok(NpzWriter { dest: dest.to_path_buf(), columns })
    }

    /// Append `values` to array `k`, `N` little-endian bytes each.
    fn append<T: Copy, const N: usize>(
        &mut self,
        k: usize,
        dtype: Dtype,
        values: &[T],
        bytes: impl Fn(T) -> [u8; N],
    ) -> io::Result<()> {
        let column = self.columns.get_mut(k).ok_or_else(|| io::Error::other(format!("no array {k}")))?;
        if column.dtype != dtype {
            return Err(io::Error::other(format!(
                "array {} holds {:?}, not {dtype:?}",
                column.name, column.dtype
            )));
        }
        column.items += values.len() as u64;
        for piece in values.chunks(APPEND_PIECE) {
            column.bytes.clear();
            column.bytes.extend(piece.iter().flat_map(|&v| bytes(v)));
            column.crc.update(&column.bytes);
            column.scratch.writer().write_all(&column.bytes)?;
        }
        Ok(())
    }

    /// Append to array `k` (a `float64` array).
    pub fn f64s(&mut self, k: usize, values: &[f64]) -> io::Result<()> {
        self.append(k, Dtype::F64, values, f64::to_le_bytes)
    }

    /// Append to array `k` (an `int64` array).
    pub fn i64s(&mut self, k: usize, values: &[i64]) -> io::Result<()> {
        self.append(k, Dtype::I64, values, i64::to_le_bytes)
    }

    /// Append to array `k` (an `int32` array).
    pub fn i32s(&mut self, k: usize, values: &[i32]) -> io::Result<()> {
        self.append(k, Dtype::I32, values, i32::to_le_bytes)
    }

    /// Append to array `k` (a `uint32` array).
    pub fn u32s(&mut self, k: usize, values: &[u32]) -> io::Result<()> {
        self.append(k, Dtype::U32, values, u32::to_le_bytes)
    }

    /// Append to array `k` (a `bool` array).
    pub fn bools(&mut self, k: usize, values: &[bool]) -> io::Result<()> {
        self.append(k, Dtype::Bool, values, |v| [v as u8])
    }

    /// Write the archive to the destination (atomically) and remove the scratch files; the
    /// copy stops between chunks when `control` is cancelled. Errors: [`Error::Write`];
    /// [`Error::Cancelled`]; [`Error::Input`] when an array's length is not a whole number of
    /// rows (a bug of the caller).
    ///
    /// The ZIP (entries stored, ZIP64 sizes and offsets, so any size) is written here rather
    /// than by a ZIP library: the checksums were taken as the data came in, so each scratch
    /// file goes into the archive by the kernel's file-to-file copy (`copy_file_range` on
    /// Linux), never read back through this process.
    pub fn finish(mut self, control: Control) -> Result<()> {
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
        let mut cancelled = false;
        let written = write_atomic_seekable(&dest, |out| {
            let mut offset = 0u64;
            let mut central = Vec::new();
            for c in columns.iter_mut() {
                let header = npy_header(c);
                let mut crc = crc32fast::Hasher::new();
                crc.update(&header);
                crc.combine(&c.crc);
                let size = header.len() as u64 + c.items * c.dtype.size();
                let entry = ZipEntry { name: format!("{}.npy", c.name), crc: crc.finalize(), size, offset };
                let local = entry.local_header();
                out.write_all(&local)?;
                out.write_all(&header)?;
                // The data: straight from the scratch file to the archive's file.
                out.flush()?;
                let mut scratch = c.scratch.reader()?;
                let file = &mut out.get_mut().0;
                let mut left = c.items * c.dtype.size();
                while left > 0 {
                    if super::interrupted() {
                        return Err(io::Error::other("interrupted by a signal"));
                    }
                    if control.cancelled() {
                        cancelled = true;
                        return Err(io::Error::other("cancelled"));
                    }
                    let moved = io::copy(&mut (&mut scratch).take(left.min(COPY_CHUNK)), file)?;
                    if moved == 0 {
                        return Err(io::Error::other(format!("the scratch file of {} ended early", c.name)));
                    }
                    left -= moved;
                }
                offset += local.len() as u64 + size;
                central.extend(entry.central_header());
            }
            out.write_all(&central)?;
            out.write_all(&end_records(columns.len() as u64, central.len() as u64, offset))
        });
        if cancelled {
            return Err(Error::Cancelled);
        }
        written
    }
}

/// One stored (uncompressed) ZIP entry, with ZIP64 sizes and offset.
struct ZipEntry {
    name: String,
    crc: u32,
    /// Bytes of the entry's data (stored: compressed = uncompressed).
    size: u64,
    /// Where its local header starts.
    offset: u64,
}

/// ZIP 4.5 (ZIP64); the DOS date 1980-01-01, 00:00.
const ZIP_VERSION: u16 = 45;
const DOS_DATE: u16 = 0x21;
/// A 32-bit field whose value is in the ZIP64 extra field.
const IN_ZIP64: u32 = u32::MAX;
/// "Made by" Unix (so the attributes below are Unix modes).
const MADE_BY_UNIX: u16 = 3 << 8;
/// A regular file, `rw-r--r--`.
const UNIX_FILE_0644: u32 = 0o100_644 << 16;

impl ZipEntry {
    /// The local file header (APPNOTE 4.3.7) with its ZIP64 extra field (sizes).
    fn local_header(&self) -> Vec<u8> {
        let mut h = Vec::with_capacity(50 + self.name.len());
        h.extend(0x0403_4b50u32.to_le_bytes());
        self.common_fields(&mut h);
        h.extend(20u16.to_le_bytes());
        h.extend(self.name.as_bytes());
        h.extend(1u16.to_le_bytes());
        h.extend(16u16.to_le_bytes());
        h.extend(self.size.to_le_bytes());
        h.extend(self.size.to_le_bytes());
        h
    }

    /// The central directory header (APPNOTE 4.3.12) with its ZIP64 extra field (sizes and
    /// the local header's offset).
    fn central_header(&self) -> Vec<u8> {
        let mut h = Vec::with_capacity(74 + self.name.len());
        // The offset in 32 bits when it fits, else in the extra field after the sizes.
        let far = u32::try_from(self.offset).ok().filter(|&o| o != IN_ZIP64);
        h.extend(0x0201_4b50u32.to_le_bytes());
        h.extend((MADE_BY_UNIX | ZIP_VERSION).to_le_bytes());
        self.common_fields(&mut h);
        h.extend((if far.is_some() { 20u16 } else { 28 }).to_le_bytes()); // extra
        h.extend(0u16.to_le_bytes()); // comment
        h.extend(0u16.to_le_bytes()); // disk
        h.extend(0u16.to_le_bytes()); // internal attributes
        h.extend(UNIX_FILE_0644.to_le_bytes()); // external attributes
        h.extend(far.unwrap_or(IN_ZIP64).to_le_bytes());
        h.extend(self.name.as_bytes());
        h.extend(1u16.to_le_bytes());
        h.extend((if far.is_some() { 16u16 } else { 24 }).to_le_bytes());
        h.extend(self.size.to_le_bytes());
        h.extend(self.size.to_le_bytes());
        if far.is_none() {
            h.extend(self.offset.to_le_bytes());
        }
        h
    }

    /// The fields the local and central headers share, in their order: version needed,
    /// flags, method (stored), time, date, CRC-32, the two sizes (in the ZIP64 extra field),
    /// the name's length.
    fn common_fields(&self, h: &mut Vec<u8>) {
        h.extend(ZIP_VERSION.to_le_bytes());
        h.extend(self.flags().to_le_bytes());
        h.extend(0u16.to_le_bytes()); // stored
        h.extend(0u16.to_le_bytes()); // time
        h.extend(DOS_DATE.to_le_bytes());
        h.extend(self.crc.to_le_bytes());
        h.extend(IN_ZIP64.to_le_bytes());
        h.extend(IN_ZIP64.to_le_bytes());
        h.extend((self.name.len() as u16).to_le_bytes());
    }

    /// General-purpose flags: bit 11 when the name is UTF-8 beyond ASCII.
    fn flags(&self) -> u16 {
        if self.name.is_ascii() {
            0
        } else {
            1 << 11
        }
    }
}

/// The ZIP64 end of central directory record and locator, then the classic end record that
/// points to them (APPNOTE 4.3.14-4.3.16), for `entries` entries whose central directory of
/// `size` bytes starts at `offset`.
fn end_records(entries: u64, size: u64, offset: u64) -> Vec<u8> {
    let mut e = Vec::with_capacity(98);
    e.extend(0x0606_4b50u32.to_le_bytes());
    e.extend(44u64.to_le_bytes());
    e.extend(ZIP_VERSION.to_le_bytes());
    e.extend(ZIP_VERSION.to_le_bytes());
    e.extend(0u32.to_le_bytes());
    e.extend(0u32.to_le_bytes());
    e.extend(entries.to_le_bytes());
    e.extend(entries.to_le_bytes());
    e.extend(size.to_le_bytes());
    e.extend(offset.to_le_bytes());
    e.extend(0x0706_4b50u32.to_le_bytes());
    e.extend(0u32.to_le_bytes());
    e.extend((offset + size).to_le_bytes());
    e.extend(1u32.to_le_bytes());
    e.extend(0x0605_4b50u32.to_le_bytes());
    e.extend(0u16.to_le_bytes());
    e.extend(0u16.to_le_bytes());
    e.extend(u16::MAX.to_le_bytes());
    e.extend(u16::MAX.to_le_bytes());
    e.extend(IN_ZIP64.to_le_bytes());
    e.extend(IN_ZIP64.to_le_bytes());
    e.extend(0u16.to_le_bytes());
    e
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
        npz.finish(Control::default()).expect("finish");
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

    /// The local headers alone (a streaming reader, as `unzip` and Java read) give the same
    /// members as the central directory: names (UTF-8 flagged), sizes and checksums.
    #[test]
    fn a_streaming_reader_finds_every_member_by_its_local_header() {
        let dir = tempfile::tempdir().expect("temp dir");
        let dest = dir.path().join("s.npz");
        let arrays: [(&str, Dtype, &[usize]); 3] =
            [("naïve_ü", Dtype::I64, &[]), ("empty", Dtype::F64, &[3]), ("flags", Dtype::Bool, &[])];
        let mut npz = NpzWriter::new(&dest, &arrays).expect("scratch");
        npz.i64s(0, &(0..20_000).collect::<Vec<i64>>()).expect("write");
        npz.bools(2, &[true, false, true]).expect("write");
        npz.finish(Control::default()).expect("finish");
        let mut central = zip::ZipArchive::new(std::fs::File::open(&dest).expect("open")).expect("zip");
        let mut stream = std::fs::File::open(&dest).expect("open");
        let mut seen = Vec::new();
        while let Some(mut member) = zip::read::read_zipfile_from_stream(&mut stream).expect("local header") {
            let mut streamed = Vec::new();
            member.read_to_end(&mut streamed).expect("read with its checksum");
            let name = member.name().to_string();
            drop(member);
            let mut direct = Vec::new();
            central.by_name(&name).expect("in the central directory").read_to_end(&mut direct).expect("read");
            assert_eq!(streamed, direct, "{name}");
            seen.push(name);
        }
        assert_eq!(seen, ["naïve_ü.npy", "empty.npy", "flags.npy"]);
    }

    #[test]
    fn bad_names_are_refused_before_any_file() {
        let dir = tempfile::tempdir().expect("temp dir");
        let dest = dir.path().join("n.npz");
        let long = "x".repeat(MAX_NAME + 1);
        for (arrays, says) in [
            (vec![("a", Dtype::F64, &[][..]), ("a", Dtype::I64, &[][..])], "twice"),
            (vec![(long.as_str(), Dtype::F64, &[][..])], "bytes"),
            (vec![("", Dtype::F64, &[][..])], "bytes"),
        ] {
            let result = NpzWriter::new(&dest, &arrays);
            assert!(matches!(&result, Err(Error::Input(m)) if m.contains(says)), "{says}");
        }
        assert_eq!(std::fs::read_dir(dir.path()).expect("dir").count(), 0);
    }

    #[test]
    fn a_cancelled_finish_leaves_nothing() {
        let dir = tempfile::tempdir().expect("temp dir");
        let dest = dir.path().join("c.npz");
        let mut npz = NpzWriter::new(&dest, &[("x", Dtype::F64, &[])]).expect("scratch");
        npz.f64s(0, &[1.0; 100]).expect("write");
        let stop = std::sync::atomic::AtomicBool::new(true);
        let result = npz.finish(Control { cancel: Some(&stop), progress: None });
        assert!(matches!(result, Err(Error::Cancelled)), "{result:?}");
        assert_eq!(std::fs::read_dir(dir.path()).expect("dir").count(), 0);
    }

    #[test]
    fn ragged_rows_are_refused_and_leave_nothing() {
        let dir = tempfile::tempdir().expect("temp dir");
        let dest = dir.path().join("b.npz");
        let mut npz = NpzWriter::new(&dest, &[("x", Dtype::F64, &[3])]).expect("scratch");
        npz.f64s(0, &[1.0, 2.0]).expect("write");
        assert!(matches!(npz.finish(Control::default()), Err(Error::Input(m)) if m.contains("whole rows")));
        assert_eq!(std::fs::read_dir(dir.path()).expect("dir").count(), 0);
    }
}
