//! Files that survive crashes and inputs that cannot exhaust memory: bounded reads, atomic
//! replacement with `fsync`, and the checksummed envelope of checkpoints.
//!
//! A checkpoint on disk is `magic (8 bytes) | format version (u32 LE) | payload | payload
//! length (u64 LE) | CRC-32 (u32 LE)`, the CRC taken over everything before it. CRC-32 (the
//! IEEE 802.3 polynomial) detects every single-bit error, every burst of up to 32 bits and all
//! but 2⁻³² of other corruptions (Koopman 2002, "32-bit cyclic redundancy codes for internet
//! applications"), so a damaged checkpoint is refused rather than loaded as another state.

use std::fs::File;
use std::io::{Read, Write};
use std::path::Path;

/// Largest scene file read [bytes] (16 MiB; a scene is a few kB of TOML).
pub const SCENE_FILE_LIMIT: u64 = 16 << 20;
/// Largest side file read: particle CSV, motion table, STL mesh [bytes] (2 GiB).
pub const DATA_FILE_LIMIT: u64 = 2 << 30;
/// Largest checkpoint read [bytes] (64 GiB: 10⁸ particles with history).
pub const CHECKPOINT_LIMIT: u64 = 64 << 30;

/// Why a bounded read failed.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// the path exists but is not a regular file (a device such as /dev/zero, a pipe, a folder)
    #[error("not a regular file (a device, pipe or folder cannot be read as an input)")]
    NotRegular,
    /// the file is larger than the limit for its kind
    #[error("file too large ({size} bytes; the limit for this input is {limit} bytes)")]
    TooLarge {
        /// size found, or read so far [bytes]
        size: u64,
        /// limit [bytes]
        limit: u64,
    },
    /// the file could not be opened or read
    #[error("{0}")]
    Io(#[from] std::io::Error),
}

/// Reads a whole regular file of at most `limit` bytes. Devices, pipes and folders are refused
/// before reading (a symlink counts as what it points to), and a file that grows past the limit
/// while it is read is refused too, so an endless input never fills the memory.
pub fn read_bounded(path: &Path, limit: u64) -> Result<Vec<u8>, ReadError> {
    let file = File::open(path)?;
    let meta = file.metadata()?;
    if !meta.is_file() {
        return Err(ReadError::NotRegular);
    }
    if meta.len() > limit {
        return Err(ReadError::TooLarge {
            size: meta.len(),
            limit,
        });
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    file.take(limit.saturating_add(1)).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(ReadError::TooLarge {
            size: bytes.len() as u64,
            limit,
        });
    }
    Ok(bytes)
}

/// [`read_bounded`] as UTF-8 text.
pub fn read_bounded_text(path: &Path, limit: u64) -> Result<String, ReadError> {
    let bytes = read_bounded(path, limit)?;
    String::from_utf8(bytes)
        .map_err(|e| ReadError::Io(std::io::Error::new(std::io::ErrorKind::InvalidData, e)))
}

/// Writes `path` atomically: the bytes from `fill` go to `PATH.tmp`, which is flushed to disk
/// (`fsync`) and renamed over `path`, and the folder is synced, so after a crash `path` holds
/// either its old or its new content, never a torn one.
pub fn write_atomic<E: From<std::io::Error>>(
    path: &Path,
    fill: impl FnOnce(&mut std::io::BufWriter<&File>) -> Result<(), E>,
) -> Result<(), E> {
    replace_file(path, true, fill)
}

/// Replaces `path` by renaming a temporary file over it, as [`write_atomic`] does, but without
/// `fsync` when `durable` is false: safe against a killed process (the file is old or new,
/// never torn), not against a power cut, at no cost per write — for VTK frames and
/// collections written many times a run.
pub fn replace_file<E: From<std::io::Error>>(
    path: &Path,
    durable: bool,
    fill: impl FnOnce(&mut std::io::BufWriter<&File>) -> Result<(), E>,
) -> Result<(), E> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = std::path::PathBuf::from(tmp);
    let file = File::create(&tmp)?;
    {
        let mut w = std::io::BufWriter::new(&file);
        fill(&mut w)?;
        w.flush()?;
    }
    if durable {
        file.sync_all()?;
    }
    drop(file);
    std::fs::rename(&tmp, path)?;
    if durable {
        sync_parent(path);
    }
    Ok(())
}

/// Syncs the folder holding `path` (so a rename survives a power cut); best effort: some file
/// systems refuse to open a folder for syncing.
pub fn sync_parent(path: &Path) {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}

/// Why a checksummed envelope was refused.
#[derive(Debug, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    /// too short to hold the header and trailer
    #[error("truncated ({0} bytes)")]
    Truncated(usize),
    /// the first bytes are not the magic of this kind of file
    #[error("bad magic (not this kind of file)")]
    BadMagic,
    /// another format version
    #[error("format version {found}; this Demeter reads version {expected}")]
    Version {
        /// version in the file
        found: u32,
        /// version this build reads
        expected: u32,
    },
    /// the stored payload length does not match the file
    #[error("length mismatch: the trailer says {stored} bytes of state, the file holds {found}")]
    Length {
        /// length stored in the trailer [bytes]
        stored: u64,
        /// length found [bytes]
        found: u64,
    },
    /// the checksum does not match: the file is damaged
    #[error(
        "checksum mismatch (stored {stored:08x}, computed {computed:08x}): the file is damaged"
    )]
    Checksum {
        /// CRC-32 stored in the trailer
        stored: u32,
        /// CRC-32 of the bytes read
        computed: u32,
    },
}

/// Length of the envelope around the payload [bytes]: magic, version, length, CRC.
const ENVELOPE: usize = 8 + 4 + 8 + 4;

/// A writer that puts the envelope's header first, then hashes and counts the payload as it
/// streams through; [`FramedWriter::finish`] appends the trailer.
pub struct FramedWriter<W: Write> {
    inner: W,
    crc: crc32fast::Hasher,
    payload: u64,
}

impl<W: Write> FramedWriter<W> {
    /// Writes the header (`magic`, `version`) and returns the writer for the payload.
    pub fn new(mut inner: W, magic: &[u8; 8], version: u32) -> std::io::Result<Self> {
        let mut crc = crc32fast::Hasher::new();
        let v = version.to_le_bytes();
        inner.write_all(magic)?;
        inner.write_all(&v)?;
        crc.update(magic);
        crc.update(&v);
        Ok(FramedWriter {
            inner,
            crc,
            payload: 0,
        })
    }

    /// Writes the trailer (payload length, CRC-32) and returns the inner writer.
    pub fn finish(mut self) -> std::io::Result<W> {
        let len = self.payload.to_le_bytes();
        self.crc.update(&len);
        self.inner.write_all(&len)?;
        let sum = self.crc.clone().finalize();
        self.inner.write_all(&sum.to_le_bytes())?;
        Ok(self.inner)
    }
}

impl<W: Write> Write for FramedWriter<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.crc.update(&buf[..n]);
        self.payload += n as u64;
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// Checks the envelope of `bytes` (magic, version, length, CRC) and returns the payload.
pub fn unframe<'a>(bytes: &'a [u8], magic: &[u8; 8], version: u32) -> Result<&'a [u8], FrameError> {
    if bytes.len() < 8 || &bytes[..8] != magic {
        return Err(if bytes.len() < ENVELOPE && magic.starts_with(bytes) {
            FrameError::Truncated(bytes.len())
        } else {
            FrameError::BadMagic
        });
    }
    if bytes.len() < ENVELOPE {
        return Err(FrameError::Truncated(bytes.len()));
    }
    let word = |at: usize| {
        let mut b = [0u8; 4];
        b.copy_from_slice(&bytes[at..at + 4]);
        u32::from_le_bytes(b)
    };
    let n = bytes.len();
    let stored_crc = word(n - 4);
    let computed = crc32fast::hash(&bytes[..n - 4]);
    if stored_crc != computed {
        return Err(FrameError::Checksum {
            stored: stored_crc,
            computed,
        });
    }
    let found = word(8);
    if found != version {
        return Err(FrameError::Version {
            found,
            expected: version,
        });
    }
    let mut len = [0u8; 8];
    len.copy_from_slice(&bytes[n - 12..n - 4]);
    let stored = u64::from_le_bytes(len);
    let payload = &bytes[12..n - 12];
    if stored != payload.len() as u64 {
        return Err(FrameError::Length {
            stored,
            found: payload.len() as u64,
        });
    }
    Ok(payload)
}

#[cfg(test)]
mod tests {
    use super::*;

    const M: &[u8; 8] = b"TESTMAGC";

    fn framed(payload: &[u8]) -> Vec<u8> {
        let mut w = FramedWriter::new(Vec::new(), M, 7).unwrap();
        w.write_all(payload).unwrap();
        w.finish().unwrap()
    }

    #[test]
    fn a_framed_payload_comes_back_and_every_single_bit_flip_is_refused() {
        let payload: Vec<u8> = (0..200u32).map(|i| (i * 37 % 251) as u8).collect();
        let bytes = framed(&payload);
        assert_eq!(unframe(&bytes, M, 7).unwrap(), &payload[..]);
        for bit in 0..bytes.len() * 8 {
            let mut b = bytes.clone();
            b[bit / 8] ^= 1 << (bit % 8);
            assert!(unframe(&b, M, 7).is_err(), "flip of bit {bit} accepted");
        }
    }

    #[test]
    fn truncated_and_foreign_files_are_refused_with_the_reason() {
        let bytes = framed(b"state");
        assert_eq!(unframe(&bytes[..5], M, 7), Err(FrameError::Truncated(5)));
        assert!(matches!(
            unframe(&bytes[..bytes.len() - 1], M, 7),
            Err(FrameError::Checksum { .. })
        ));
        assert_eq!(
            unframe(b"PK\x03\x04 zip file....", M, 7),
            Err(FrameError::BadMagic)
        );
        assert!(matches!(
            unframe(&bytes, M, 8),
            Err(FrameError::Version { found: 7, .. })
        ));
    }

    #[test]
    fn bounded_reads_refuse_devices_and_files_over_the_limit() {
        assert!(matches!(
            read_bounded(Path::new("/dev/zero"), 1 << 20),
            Err(ReadError::NotRegular)
        ));
        let dir = std::env::temp_dir().join(format!("demeter-files-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("ten.bin");
        std::fs::write(&p, [0u8; 10]).unwrap();
        assert_eq!(read_bounded(&p, 10).unwrap().len(), 10);
        assert!(matches!(
            read_bounded(&p, 9),
            Err(ReadError::TooLarge { size: 10, limit: 9 })
        ));
        write_atomic::<std::io::Error>(&p, |w| w.write_all(b"new")).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"new");
        assert!(!dir.join("ten.bin.tmp").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
