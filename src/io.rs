//! Writing result files: atomically (write to a temporary file beside the target, then rename
//! it over the target; a reader never sees half a file, a failed or killed write leaves the old
//! file), as text, JSON or PNG, and reading the JSON back with errors that name the file.

use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::Path;

use image::RgbImage;
use serde::de::DeserializeOwned;
use serde::Serialize;

use crate::error::{Error, Result};

/// What [`write_atomic`] fills: the temporary file, buffered. After its first I/O error (a
/// full disk, say) it takes whatever else is written without writing it, moving a cursor of its
/// own, so that a writer wrapped around it that finishes itself on drop (a zip archive) fails
/// once, with the error `fill` reports, and prints nothing of its own ("ZipWriter drop failed").
pub struct Output<'a> {
    file: BufWriter<&'a File>,
    /// The first I/O error, which a writer wrapped around this one may not pass on whole.
    failed: Option<String>,
    /// Where the next byte goes, and the end of what was written (real or not).
    position: u64,
    end: u64,
}

impl Output<'_> {
    fn failing<T>(&mut self, result: std::io::Result<T>) -> std::io::Result<T> {
        if let Err(e) = &result {
            self.failed.get_or_insert_with(|| e.to_string());
        }
        result
    }

    fn moved_to(&mut self, position: u64) {
        self.position = position;
        self.end = self.end.max(position);
    }
}

impl Write for Output<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = if self.failed.is_some() {
            buf.len()
        } else {
            let written = self.file.write(buf);
            self.failing(written)?
        };
        self.moved_to(self.position + n as u64);
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        if self.failed.is_some() {
            return Ok(());
        }
        let flushed = self.file.flush();
        self.failing(flushed)
    }
}

impl Seek for Output<'_> {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        let to = if self.failed.is_some() {
            let from = |base: u64, offset: i64| base.checked_add_signed(offset).unwrap_or(0);
            match pos {
                SeekFrom::Start(n) => n,
                SeekFrom::Current(d) => from(self.position, d),
                SeekFrom::End(d) => from(self.end, d),
            }
        } else {
            let moved = self.file.seek(pos);
            self.failing(moved)?
        };
        self.moved_to(to);
        Ok(to)
    }
}

/// An error creating the temporary that `path` is written through, as an error of `path`:
/// tempfile adds the temporary's hidden name to the message, which tells a user nothing, so the
/// operating system's own error is kept alone.
pub fn temporary_error(path: &Path, e: std::io::Error) -> Error {
    let message = e.to_string();
    match message.split_once(" at path ") {
        Some((os_error, _)) => Error::io(path, std::io::Error::new(e.kind(), os_error.to_string())),
        None => Error::io(path, e),
    }
}

/// Writes `path` through `fill`, atomically. `fill`'s error message is reported with the path.
pub fn write_atomic(path: &Path, fill: impl FnOnce(&mut Output) -> std::result::Result<(), String>) -> Result<()> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let prefix = temporary_prefix(path);
    remove_stale_temporaries(dir, &prefix);
    let tmp = tempfile::Builder::new().prefix(&prefix).tempfile_in(dir).map_err(|e| temporary_error(path, e))?;
    {
        let mut writer = Output { file: BufWriter::new(tmp.as_file()), failed: None, position: 0, end: 0 };
        let failed = |message| Error::Write { path: path.to_path_buf(), message };
        let filled = fill(&mut writer);
        match (filled, writer.failed.take()) {
            (Ok(()), None) => {}
            (Ok(()), Some(io)) => return Err(failed(io)),
            // The writer's own message may have lost the cause ("zip file error: i/o error").
            (Err(message), Some(io)) if !message.contains(&io) => return Err(failed(format!("{message}: {io}"))),
            (Err(message), _) => return Err(failed(message)),
        }
        writer.flush().map_err(|e| failed(e.to_string()))?;
    }
    tmp.as_file().sync_all().map_err(|e| Error::io(path, e))?;
    // Temporary files are private (0600); a result file should be readable like any other.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let readable = std::fs::Permissions::from_mode(0o644);
        std::fs::set_permissions(tmp.path(), readable).map_err(|e| Error::io(path, e))?;
    }
    tmp.persist(path).map_err(|e| Error::io(path, e.error))?;
    Ok(())
}

/// The name prefix of the temporary files and folders that stand in for `path` while it is
/// written: `.NAME.tmp-`, so that they are hidden and say what they were for.
pub fn temporary_prefix(path: &Path) -> String {
    let name = path.file_name().map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned());
    format!(".{name}.tmp-")
}

/// Removes what a killed write of the same target left in `dir`: files and folders whose
/// names start with `prefix` (see [`temporary_prefix`]). Only this target's: a write of
/// another file beside it is never touched. Failing to remove one is not an error.
pub fn remove_stale_temporaries(dir: &Path, prefix: &str) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for entry in entries.flatten() {
        if entry.file_name().to_string_lossy().starts_with(prefix) {
            let path = entry.path();
            let _ = if path.is_dir() { std::fs::remove_dir_all(&path) } else { std::fs::remove_file(&path) };
        }
    }
}

/// Writes `text` to `path` atomically unless `path` exists; returns whether it wrote. Of
/// several processes that claim the same path at once (shards starting on a shared folder),
/// exactly one writes it, and the others then read what it wrote. Its temporary is named
/// apart from [`write_atomic`]'s, which a concurrent writer would remove as stale, and is
/// locked while it lives, so that the temporary of a killed claim (unlocked) is removed by the
/// next one, and a live claim's never.
pub fn write_new_text(path: &Path, text: &str) -> Result<bool> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let name = path.file_name().map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned());
    let prefix = format!(".{name}.claim-");
    remove_unlocked(dir, &prefix);
    // A claim removed between its creation and its lock (by the line above, in another
    // process) cannot be persisted: claim again.
    for _ in 0..3 {
        let tmp = tempfile::Builder::new().prefix(&prefix).tempfile_in(dir).map_err(|e| temporary_error(path, e))?;
        tmp.as_file().lock().map_err(|e| Error::io(path, e))?;
        let mut file = tmp.as_file();
        file.write_all(text.as_bytes()).and_then(|()| file.sync_all()).map_err(|e| Error::io(path, e))?;
        // Through the handle, not the name: another claim may remove the name meanwhile.
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let readable = std::fs::Permissions::from_mode(0o644);
            file.set_permissions(readable).map_err(|e| Error::io(path, e))?;
        }
        match tmp.persist_noclobber(path) {
            Ok(_) => return Ok(true),
            Err(e) if e.error.kind() == std::io::ErrorKind::AlreadyExists => return Ok(false),
            Err(e) if e.error.kind() == std::io::ErrorKind::NotFound => continue,
            Err(e) => return Err(Error::io(path, e.error)),
        }
    }
    Err(Error::io(path, std::io::Error::other("its claim was removed three times over")))
}

/// Removes the files in `dir` whose names start with `prefix` and that no process holds
/// locked: what killed claims left. Failing to remove one is not an error.
fn remove_unlocked(dir: &Path, prefix: &str) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for entry in entries.flatten() {
        if !entry.file_name().to_string_lossy().starts_with(prefix) {
            continue;
        }
        if let Ok(file) = File::open(entry.path()) {
            if file.try_lock().is_ok() {
                let _ = std::fs::remove_file(entry.path());
            }
        }
    }
}

/// Writes `text` to `path` atomically.
pub fn write_text(path: &Path, text: &str) -> Result<()> {
    write_atomic(path, |w| w.write_all(text.as_bytes()).map_err(|e| e.to_string()))
}

/// Writes `value` as pretty JSON (with a final newline) to `path` atomically.
pub fn write_json(path: &Path, value: &impl Serialize) -> Result<()> {
    let text = serde_json::to_string_pretty(value).expect("results serialise");
    write_text(path, &(text + "\n"))
}

/// Reads the JSON file `path`; a file that does not parse as `T` is an error naming it.
pub fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::read(path, e))?;
    serde_json::from_str(&text).map_err(|e| Error::Json { path: path.to_path_buf(), message: e.to_string() })
}

/// Writes `img` to `path` as a PNG, atomically.
pub fn write_png(path: &Path, img: &RgbImage) -> Result<()> {
    write_atomic(path, |w| img.write_to(w, image::ImageFormat::Png).map_err(|e| e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_error_creating_a_temporary_names_the_destination_alone() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("missing");
        let e = tempfile::Builder::new().prefix(".out.npz.tmp-").tempfile_in(&missing).unwrap_err();
        assert!(e.to_string().contains(" at path "), "tempfile names its temporary: {e}");
        let error = temporary_error(&missing.join("out.npz"), e).to_string();
        assert!(error.starts_with(&missing.join("out.npz").display().to_string()), "{error}");
        assert!(error.contains("No such file or directory") && !error.contains(".tmp-"), "{error}");
    }

    #[test]
    fn a_write_removes_what_a_killed_write_of_the_same_file_left_and_nothing_else() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("results.csv");
        // What a SIGKILL mid-write leaves: a temporary file (and, from a checkpoint, a folder).
        let stale_file = dir.path().join(format!("{}abc123", temporary_prefix(&target)));
        let stale_dir = dir.path().join(format!("{}def456-old", temporary_prefix(&target)));
        std::fs::write(&stale_file, "half").unwrap();
        std::fs::create_dir(&stale_dir).unwrap();
        // Another file's temporary and the user's own hidden file stay.
        let other = dir.path().join(format!("{}xyz", temporary_prefix(&dir.path().join("summary.json"))));
        let user = dir.path().join(".results.csv.notes");
        std::fs::write(&other, "in progress").unwrap();
        std::fs::write(&user, "mine").unwrap();
        write_text(&target, "a,b\n").unwrap();
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "a,b\n");
        assert!(!stale_file.exists() && !stale_dir.exists(), "the stale temporaries are gone");
        assert!(other.exists() && user.exists(), "nothing else is touched");
        let names: Vec<String> =
            std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into()).collect();
        assert_eq!(names.len(), 3, "{names:?}");
    }

    #[test]
    fn of_many_claims_of_one_file_at_once_exactly_one_writes_it() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("experiment.json");
        let wrote: Vec<bool> = std::thread::scope(|s| {
            let claims: Vec<_> = (0..8)
                .map(|i| {
                    s.spawn({
                        let t = &target;
                        move || write_new_text(t, &format!("{i}\n")).unwrap()
                    })
                })
                .collect();
            claims.into_iter().map(|c| c.join().unwrap()).collect()
        });
        assert_eq!(wrote.iter().filter(|&&w| w).count(), 1, "{wrote:?}");
        let winner = wrote.iter().position(|&w| w).unwrap();
        assert_eq!(std::fs::read_to_string(&target).unwrap(), format!("{winner}\n"));
        assert!(!write_new_text(&target, "late\n").unwrap(), "an existing file is never replaced");
        let names: Vec<String> =
            std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into()).collect();
        assert_eq!(names, ["experiment.json"], "no temporary is left");
    }

    /// A kill between a claim's temporary and its rename leaves the temporary (unlocked, its
    /// process gone): the next claim removes it, and leaves a live claim's (locked) alone.
    #[test]
    fn a_killed_claims_temporary_is_removed_and_a_live_ones_kept() {
        let dir = tempfile::tempdir().unwrap();
        let (killed, live) = (dir.path().join(".s.json.claim-killed"), dir.path().join(".s.json.claim-live"));
        std::fs::write(&killed, "0").unwrap();
        std::fs::write(&live, "1").unwrap();
        let held = File::open(&live).unwrap();
        held.lock().unwrap();
        assert!(write_new_text(&dir.path().join("s.json"), "2\n").unwrap());
        assert!(!killed.exists(), "the killed claim's temporary is removed");
        assert!(live.exists(), "a claim in progress keeps its temporary");
    }
}
