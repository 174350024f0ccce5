//! Checks an `.npz` before its arrays are read. ndarray-npy allocates what a member's header
//! declares before it reads the data, so a damaged or hand-made header (a shape of 2⁴⁰ rows)
//! would abort the process instead of failing. Here every member must hold the bytes its
//! header declares, by the zip's sizes, which its compressed bytes bound (deflate expands at
//! most about 1 032-fold); and no name may be stored twice, since the zip reader silently
//! keeps only one of them.

use ndarray_npy::npy::header::Header;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

use crate::error::{Error, Result};

/// The most bytes deflate makes of one compressed byte.
const DEFLATE_MAX_RATIO: u64 = 1032;

/// `Ok` when every member of the `.npz` at `path` can be read within the bytes it has.
pub fn check_members(path: &Path) -> Result<()> {
    let npz_err = |message: String| Error::Npz { path: path.to_path_buf(), message };
    let file = File::open(path).map_err(|e| Error::read(path, e))?;
    let file_len = file.metadata().map_err(|e| Error::read(path, e))?.len();
    let mut zip = zip::ZipArchive::new(file).map_err(|e| npz_err(e.to_string()))?;
    if let Some(stored) = stored_entries(path)? {
        if stored != zip.len() {
            let message = format!("stores {stored} members under {} names: a name is stored twice", zip.len());
            return Err(npz_err(message));
        }
    }
    for i in 0..zip.len() {
        let mut entry = zip.by_index(i).map_err(|e| npz_err(e.to_string()))?;
        let name = entry.name().trim_end_matches(".npy").to_string();
        let (size, compressed) = (entry.size(), entry.compressed_size());
        let most = match entry.compression() {
            zip::CompressionMethod::Stored => compressed,
            _ => compressed.saturating_mul(DEFLATE_MAX_RATIO),
        };
        if size > most || compressed > file_len {
            let message = format!("claims {size} bytes from {compressed} compressed ones: the file is damaged");
            return Err(Error::dataset(path, &name, message));
        }
        let header = read_header(&mut entry, size).map_err(|message| Error::dataset(path, &name, message))?;
        let declared = header.shape.iter().try_fold(item_size(&header), |n, &d| n.checked_mul(d as u64));
        if declared.is_none_or(|bytes| bytes > size) {
            let message = format!("its header declares shape {:?}, more than its {size} bytes hold", header.shape);
            return Err(Error::dataset(path, &name, message));
        }
    }
    Ok(())
}

/// The `.npy` header of a member of `size` bytes. Its length is checked against `size` first:
/// the header reader allocates the length that versions 2 and 3 state in four bytes (4 GiB).
fn read_header(entry: &mut impl Read, size: u64) -> std::result::Result<Header, String> {
    let not_npy = |what: &str| format!("not a .npy array: {what}");
    let mut prefix = [0u8; 12];
    entry.read_exact(&mut prefix[..10]).map_err(|e| not_npy(&e.to_string()))?;
    if &prefix[..6] != b"\x93NUMPY" {
        return Err(not_npy("it does not start with the .npy magic string"));
    }
    let (prefix_len, header_len) = match prefix[6] {
        1 => (10, u16::from_le_bytes([prefix[8], prefix[9]]) as u64),
        2 | 3 => {
            entry.read_exact(&mut prefix[10..]).map_err(|e| not_npy(&e.to_string()))?;
            (12, u32::from_le_bytes([prefix[8], prefix[9], prefix[10], prefix[11]]) as u64)
        }
        v => return Err(not_npy(&format!("version {v} of the format is unknown"))),
    };
    if prefix_len + header_len > size {
        return Err(not_npy(&format!("its header claims {header_len} bytes of the member's {size}")));
    }
    Header::from_reader(&mut (&prefix[..prefix_len as usize]).chain(entry)).map_err(|e| not_npy(&e.to_string()))
}

/// Bytes per element of a plain dtype (`'<f4'`: 4), else 1: a lower bound either way.
fn item_size(header: &Header) -> u64 {
    let text = header.type_descriptor.to_string();
    let descr = text.trim_matches('\'');
    let digits = descr.get(2..).filter(|_| descr.len() > 2).unwrap_or("");
    digits.parse::<u64>().ok().filter(|&n| (1..=16).contains(&n)).unwrap_or(1)
}

/// The member count that the zip's end-of-central-directory record states, which counts a
/// name stored twice twice; `None` for ZIP64 archives (which state it elsewhere).
fn stored_entries(path: &Path) -> Result<Option<usize>> {
    const SIGNATURE: [u8; 4] = [0x50, 0x4b, 0x05, 0x06];
    let mut file = File::open(path).map_err(|e| Error::read(path, e))?;
    let len = file.metadata().map_err(|e| Error::read(path, e))?.len();
    // The record is 22 bytes and a comment of at most 65 535.
    let tail = len.min(22 + 65_535);
    file.seek(SeekFrom::Start(len - tail)).map_err(|e| Error::read(path, e))?;
    let mut bytes = Vec::with_capacity(tail as usize);
    file.read_to_end(&mut bytes).map_err(|e| Error::read(path, e))?;
    // The record is where a signature is followed by the comment length it states, so that a
    // comment holding the signature is not taken for it.
    let is_record = |at: usize| {
        let ends_file = |c: &[u8]| at + 22 + u16::from_le_bytes([c[0], c[1]]) as usize == bytes.len();
        bytes[at..].starts_with(&SIGNATURE) && bytes.get(at + 20..at + 22).is_some_and(ends_file)
    };
    let Some(at) = (0..bytes.len()).rev().find(|&at| is_record(at)) else { return Ok(None) };
    let count = u16::from_le_bytes([bytes[at + 10], bytes[at + 11]]);
    Ok((count != u16::MAX).then_some(count as usize))
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array1;
    use ndarray_npy::NpzWriter;
    use std::io::Write;

    fn npz_of(members: &[(&str, Vec<u8>)]) -> tempfile::NamedTempFile {
        let file = tempfile::NamedTempFile::new().unwrap();
        let mut zip = zip::ZipWriter::new(file.reopen().unwrap());
        for (name, bytes) in members {
            zip.start_file(*name, zip::write::SimpleFileOptions::default()).unwrap();
            zip.write_all(bytes).unwrap();
        }
        zip.finish().unwrap();
        file
    }

    /// A `.npy` of `data` f32 values under a header that declares `shape`.
    fn npy(shape: &str, data: usize) -> Vec<u8> {
        let dict = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': {shape}, }}");
        let mut header = dict.into_bytes();
        while (10 + header.len() + 1) % 64 != 0 {
            header.push(b' ');
        }
        header.push(b'\n');
        let mut out = b"\x93NUMPY\x01\x00".to_vec();
        out.extend((header.len() as u16).to_le_bytes());
        out.extend(header);
        out.extend(vec![0u8; 4 * data]);
        out
    }

    #[test]
    fn a_header_declaring_more_than_its_bytes_is_refused_before_any_allocation() {
        let npz = npz_of(&[("rewards.npy", npy("(1099511627776,)", 4))]);
        let message = check_members(npz.path()).unwrap_err().to_string();
        assert!(message.contains("`rewards`") && message.contains("1099511627776"), "{message}");
        // The same header with its bytes passes.
        let npz = npz_of(&[("rewards.npy", npy("(4,)", 4))]);
        check_members(npz.path()).unwrap();
    }

    #[test]
    fn a_header_length_beyond_the_member_is_refused_before_it_is_allocated() {
        // Version 2 states the header's length in four bytes: here 4 GiB.
        let npz = npz_of(&[("actions.npy", b"\x93NUMPY\x02\x00\xff\xff\xff\xff{'descr'".to_vec())]);
        let message = check_members(npz.path()).unwrap_err().to_string();
        assert!(message.contains("`actions`") && message.contains("claims 4294967295 bytes"), "{message}");
        let npz = npz_of(&[("actions.npy", b"\x93NUMP".to_vec())]);
        let message = check_members(npz.path()).unwrap_err().to_string();
        assert!(message.contains("`actions`") && message.contains("not a .npy array"), "{message}");
    }

    #[test]
    fn a_name_stored_twice_is_refused() {
        let file = tempfile::NamedTempFile::new().unwrap();
        let mut npz = NpzWriter::new(file.reopen().unwrap());
        npz.add_array("rewards", &Array1::<f32>::zeros(3)).unwrap();
        npz.finish().unwrap();
        check_members(file.path()).unwrap();
        // Two members of one name, as Python's zipfile writes them (with a warning): written
        // under names of one length, then renamed in the bytes (the CRCs cover the data only).
        let twice = npz_of(&[("rewards.npy", npy("(4,)", 4)), ("rewardX.npy", npy("(2,)", 2))]);
        let mut bytes = std::fs::read(twice.path()).unwrap();
        for i in 0..bytes.len() - 11 {
            if &bytes[i..i + 11] == b"rewardX.npy" {
                bytes[i + 6] = b's';
            }
        }
        std::fs::write(twice.path(), bytes).unwrap();
        let message = check_members(twice.path()).unwrap_err().to_string();
        assert!(message.contains("stores 2 members under 1 names"), "{message}");
    }

    #[test]
    fn item_sizes_come_from_the_descriptor() {
        let size_of = |descr: &str| {
            let mut bytes = npy("(1,)", 0);
            let at = bytes.windows(3).position(|w| w == b"<f4").unwrap();
            bytes[at..at + 3].copy_from_slice(descr.as_bytes());
            let header = Header::from_reader(&mut bytes.as_slice()).unwrap();
            item_size(&header)
        };
        let sizes: Vec<u64> = ["<f4", "<f8", "|b1", "<i8"].iter().map(|d| size_of(d)).collect();
        assert_eq!(sizes, [4, 8, 1, 8]);
    }
}
