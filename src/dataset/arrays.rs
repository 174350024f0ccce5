//! Named arrays of an open `.npz`, read in whatever dtype numpy wrote them, with errors that
//! name the file and the array.

use ndarray::{Array1, Array2, ArrayD, IxDyn};
use ndarray_npy::{NpzReader, ReadDataError, ReadableElement};
use py_literal::Value as PyValue;
use std::fs::File;
use std::io::{BufReader, Read, Seek};
use std::path::{Path, PathBuf};

use super::npz_guard;
use crate::error::{Error, Result};

/// Reads named arrays of an open `.npz`, converting accepted dtypes.
pub(crate) struct ArrayReader<R: Read + Seek> {
    npz: NpzReader<R>,
    names: Vec<String>,
    path: PathBuf,
}

impl ArrayReader<BufReader<File>> {
    /// Opens `path` after checking that its members cannot expand beyond what they claim.
    pub fn open(path: &Path) -> Result<Self> {
        if path.is_dir() {
            return Err(Error::Read { path: path.to_path_buf(), message: "is a folder, not an .npz file".into() });
        }
        npz_guard::check_members(path)?;
        let file = File::open(path).map_err(|e| Error::read(path, e))?;
        let npz_err = |e: ndarray_npy::ReadNpzError| Error::Npz { path: path.to_path_buf(), message: e.to_string() };
        let mut npz = NpzReader::new(BufReader::new(file)).map_err(npz_err)?;
        let names = npz.names().map_err(npz_err)?;
        Ok(ArrayReader { npz, names, path: path.to_path_buf() })
    }
}

impl<R: Read + Seek> ArrayReader<R> {
    pub fn has(&self, name: &str) -> bool {
        self.names.iter().any(|n| n == name)
    }

    pub fn require(&self, name: &str) -> Result<()> {
        if self.has(name) {
            return Ok(());
        }
        let message = format!("is missing (the file has: {})", self.names.join(", "));
        Err(Error::dataset(&self.path, name, message))
    }

    /// `name` of whichever dtype it holds, of any shape.
    fn numbers(&mut self, name: &str) -> Result<Numbers> {
        self.require(name)?;
        macro_rules! try_as {
            ($t:ty, $variant:ident, $convert:expr) => {
                if let Ok(a) = self.npz.by_name::<ndarray::OwnedRepr<$t>, IxDyn>(name) {
                    return Ok(Numbers::$variant(a.as_standard_layout().mapv($convert)));
                }
            };
        }
        // float32, the usual case, is kept as it is: the observations may be gigabytes.
        if let Ok(a) = self.npz.by_name::<ndarray::OwnedRepr<f32>, IxDyn>(name) {
            return Ok(Numbers::Float32(a.as_standard_layout().into_owned()));
        }
        try_as!(f64, Float, |v| v);
        try_as!(u8, Bytes, |v| v);
        try_as!(i64, Int, |v| v);
        try_as!(i32, Int, i64::from);
        try_as!(i16, Int, i64::from);
        try_as!(i8, Int, i64::from);
        try_as!(u16, Int, i64::from);
        try_as!(u32, Int, i64::from);
        try_as!(u64, Int, |v| i64::try_from(v).unwrap_or(i64::MAX));
        try_as!(bool, Bool, |v| v);
        let message = "has a dtype this reader does not know; expected a numeric or bool array";
        Err(Error::dataset(&self.path, name, message))
    }

    pub fn shape_error(&self, name: &str, expected: &str, shape: &[usize]) -> Error {
        Error::dataset(&self.path, name, format!("expected {expected}, got shape {shape:?}"))
    }

    /// `name` as [n, d] floats, in the shapes `accept` allows.
    fn floats(&mut self, name: &str, accept: Accept) -> Result<Array2<f32>> {
        let images = accept == Accept::Images;
        let (values, shape) = match self.numbers(name)? {
            Numbers::Float32(a) => {
                let shape = a.shape().to_vec();
                (a.into_raw_vec_and_offset().0, shape)
            }
            Numbers::Float(a) => (a.iter().map(|&v| v as f32).collect::<Vec<_>>(), a.shape().to_vec()),
            Numbers::Bytes(a) if images => (a.iter().map(|&v| f32::from(v) / 255.0).collect(), a.shape().to_vec()),
            other => {
                let expected = if images { "float32, float64 or uint8" } else { "float32 or float64" };
                return Err(Error::dataset(
                    &self.path,
                    name,
                    format!("expected {expected} values, got {}", other.dtype()),
                ));
            }
        };
        match shape.as_slice() {
            [n, d] => Ok(Array2::from_shape_vec((*n, *d), values).expect("shape")),
            [n] if accept == Accept::Column => Ok(Array2::from_shape_vec((*n, 1), values).expect("shape")),
            [n, rest @ ..] if images && rest.len() >= 2 => {
                let d = rest.iter().product();
                Ok(Array2::from_shape_vec((*n, d), values).expect("shape"))
            }
            _ => {
                let expected = match accept {
                    Accept::Matrix => "a 2-D array [n, k]",
                    Accept::Column => "a 2-D array [n, k] or a 1-D one [n]",
                    Accept::Images => "[n, d], [n, H, W] or [n, H, W, C]",
                };
                Err(self.shape_error(name, expected, &shape))
            }
        }
    }

    pub fn float_2d(&mut self, name: &str) -> Result<Array2<f32>> {
        self.floats(name, Accept::Matrix)
    }

    /// `name` as [n, d] floats, a 1-D [n] as one column [n, 1].
    pub fn float_columns(&mut self, name: &str) -> Result<Array2<f32>> {
        self.floats(name, Accept::Column)
    }

    /// `name` as [n, d] floats, uint8 too (scaled to [0, 1]), and [n, H, W, C] or [n, H, W]
    /// images flattened row-major: index (y·W + x)·C + c.
    pub fn images(&mut self, name: &str) -> Result<Array2<f32>> {
        self.floats(name, Accept::Images)
    }

    pub fn float_1d(&mut self, name: &str) -> Result<Array1<f32>> {
        match self.numbers(name)? {
            Numbers::Float32(a) if a.ndim() == 1 => Ok(a.iter().copied().collect()),
            Numbers::Float(a) if a.ndim() == 1 => Ok(a.iter().map(|&v| v as f32).collect()),
            Numbers::Float32(a) => Err(self.shape_error(name, "a 1-D array [n]", a.shape())),
            Numbers::Float(a) => Err(self.shape_error(name, "a 1-D array [n]", a.shape())),
            other => Err(Error::dataset(
                &self.path,
                name,
                format!("expected float32 or float64 values, got {}", other.dtype()),
            )),
        }
    }

    /// `name` as [n] integers of any width (bool refused).
    pub fn int_1d(&mut self, name: &str) -> Result<Array1<i64>> {
        let a = match self.numbers(name)? {
            Numbers::Int(a) => a,
            Numbers::Bytes(a) => a.mapv(i64::from),
            other => {
                return Err(Error::dataset(&self.path, name, format!("expected integer values, got {}", other.dtype())))
            }
        };
        match a.ndim() {
            1 => Ok(a.iter().copied().collect()),
            _ => Err(self.shape_error(name, "a 1-D array [n]", a.shape())),
        }
    }

    /// `name` as [n] bools, from bools or 0/1 integers of any width.
    /// A UTF-8 text stored as a 1-D uint8 array.
    pub fn text(&mut self, name: &str) -> Result<String> {
        match self.numbers(name)? {
            Numbers::Bytes(a) if a.ndim() == 1 => String::from_utf8(a.iter().copied().collect())
                .map_err(|_| Error::dataset(&self.path, name, "expected UTF-8 text as uint8 bytes")),
            Numbers::Bytes(a) => Err(self.shape_error(name, "a 1-D array of bytes", a.shape())),
            other => {
                Err(Error::dataset(&self.path, name, format!("expected UTF-8 text as uint8, got {}", other.dtype())))
            }
        }
    }

    /// `name` as [n] strings, from numpy's `str` (`<U…`) or `bytes` (`|S…`) arrays, trailing
    /// NULs dropped. Object arrays (pickled) are refused: reading them would run pickle.
    pub fn strings(&mut self, name: &str) -> Result<Vec<String>> {
        self.require(name)?;
        let a = self.npz.by_name::<ndarray::OwnedRepr<NpyString>, IxDyn>(name).map_err(|e| {
            let message = format!("expected a numpy str or bytes array (dtype <U… or |S…): {e}");
            Error::dataset(&self.path, name, message)
        })?;
        if a.ndim() != 1 {
            return Err(self.shape_error(name, "a 1-D array [n]", a.shape()));
        }
        Ok(a.into_iter().map(|s| s.0).collect())
    }

    pub fn bool_1d(&mut self, name: &str) -> Result<Array1<bool>> {
        let a = match self.numbers(name)? {
            Numbers::Bool(a) if a.ndim() == 1 => return Ok(a.iter().copied().collect()),
            Numbers::Bool(a) => return Err(self.shape_error(name, "a 1-D array [n]", a.shape())),
            Numbers::Int(a) => a,
            Numbers::Bytes(a) => a.mapv(i64::from),
            Numbers::Float(_) | Numbers::Float32(_) => {
                return Err(Error::dataset(&self.path, name, "expected bool (or 0/1 integer) values, got float"))
            }
        };
        if a.ndim() != 1 {
            return Err(self.shape_error(name, "a 1-D array [n]", a.shape()));
        }
        if let Some(t) = a.iter().position(|&v| v != 0 && v != 1) {
            return Err(Error::dataset(&self.path, name, format!("row {t} holds {}, expected 0 or 1", a[t])));
        }
        Ok(a.iter().map(|&v| v == 1).collect())
    }
}

/// An array as read, by kind of dtype.
/// The shapes [`ArrayReader::floats`] takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Accept {
    Matrix,
    Column,
    Images,
}

enum Numbers {
    Float32(ArrayD<f32>),
    /// float64, and float32 where converted.
    Float(ArrayD<f64>),
    /// uint8: images, or small integers.
    Bytes(ArrayD<u8>),
    Int(ArrayD<i64>),
    Bool(ArrayD<bool>),
}

impl Numbers {
    fn dtype(&self) -> &'static str {
        match self {
            Numbers::Float(_) | Numbers::Float32(_) => "float",
            Numbers::Bytes(_) => "uint8",
            Numbers::Int(_) => "integer",
            Numbers::Bool(_) => "bool",
        }
    }
}

/// One element of a numpy string array: `<U{w}` (w UCS-4 code units, little-endian) or
/// `|S{w}` (w bytes, read as UTF-8).
struct NpyString(String);

impl ReadableElement for NpyString {
    fn read_to_end_exact_vec<R: Read>(
        mut reader: R,
        type_desc: &PyValue,
        len: usize,
    ) -> std::result::Result<Vec<Self>, ReadDataError> {
        let wrong = || ReadDataError::WrongDescriptor(type_desc.clone());
        let PyValue::String(descr) = type_desc else { return Err(wrong()) };
        let (unit, width) = match descr.split_at_checked(2).ok_or_else(wrong)? {
            ("<U", w) => (4, w),
            ("|S", w) => (1, w),
            _ => return Err(wrong()),
        };
        let item = width.parse::<usize>().map_err(|_| wrong())? * unit;
        let mut bytes = Vec::new();
        reader.read_to_end(&mut bytes)?;
        let expected = item.checked_mul(len).ok_or(ReadDataError::MissingData)?;
        if bytes.len() < expected {
            return Err(ReadDataError::MissingData);
        }
        if bytes.len() > expected {
            return Err(ReadDataError::ExtraBytes(bytes.len() - expected));
        }
        if item == 0 {
            return Ok((0..len).map(|_| NpyString(String::new())).collect());
        }
        bytes.chunks_exact(item).map(|chunk| decode(chunk, unit).map(NpyString)).collect()
    }
}

fn decode(chunk: &[u8], unit: usize) -> std::result::Result<String, ReadDataError> {
    let invalid = |what: &str| ReadDataError::ParseData(format!("an element is not valid {what}").into());
    let text = if unit == 4 {
        let chars = chunk.chunks_exact(4).map(|c| char::from_u32(u32::from_le_bytes([c[0], c[1], c[2], c[3]])));
        chars.collect::<Option<String>>().ok_or_else(|| invalid("UCS-4"))?
    } else {
        String::from_utf8(chunk.to_vec()).map_err(|_| invalid("UTF-8"))?
    };
    Ok(text.trim_end_matches('\0').to_owned())
}
