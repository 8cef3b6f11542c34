//! Raw little-endian f64 / f32 samples: memory-mapped files, or a byte stream from stdin.

use std::fs::File;
use std::io::{self, Read};

use memmap2::{Mmap, MmapOptions};

use crate::IoError;
use crate::stream::{ChunkSource, Compression, open_reader};

fn decode(bytes: &[u8], width: usize, out: &mut Vec<f64>) {
    if width == 8 {
        out.extend(
            bytes
                .chunks_exact(8)
                .map(|b| f64::from_le_bytes(b.try_into().expect("8-byte chunk"))),
        );
    } else {
        out.extend(
            bytes
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes(b.try_into().expect("4-byte chunk")) as f64),
        );
    }
}

/// A memory-mapped raw file: no copy of the whole file is made.
struct MappedRaw {
    map: Mmap,
    width: usize,
    position: usize,
}

impl ChunkSource for MappedRaw {
    fn read_chunk(&mut self, out: &mut Vec<f64>, max: usize) -> Result<usize, IoError> {
        let end = (self.position + max * self.width).min(self.map.len());
        decode(&self.map[self.position..end], self.width, out);
        let read = (end - self.position) / self.width;
        self.position = end;
        Ok(read)
    }
    fn len_hint(&self) -> Option<u64> {
        Some((self.map.len() / self.width) as u64)
    }
}

/// Raw samples from a byte stream (stdin), with a check that it ends on a sample boundary.
struct StreamedRaw<R: Read> {
    reader: R,
    width: usize,
    buffer: Vec<u8>,
    pending: usize,
    total_bytes: u64,
    name: String,
}

impl<R: Read> ChunkSource for StreamedRaw<R> {
    fn read_chunk(&mut self, out: &mut Vec<f64>, max: usize) -> Result<usize, IoError> {
        let want = max * self.width;
        if self.buffer.len() < want {
            self.buffer.resize(want, 0);
        }
        // Fill the buffer as far as possible; a short read is not the end of a pipe.
        while self.pending < want {
            match self.reader.read(&mut self.buffer[self.pending..want]) {
                Ok(0) => break,
                Ok(n) => {
                    self.pending += n;
                    self.total_bytes += n as u64;
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(cause) => {
                    return Err(IoError::Read {
                        path: self.name.clone(),
                        cause,
                    });
                }
            }
        }
        let whole = self.pending / self.width * self.width;
        if whole == 0 && self.pending > 0 {
            return Err(IoError::TruncatedStream {
                name: self.name.clone(),
                bytes: self.total_bytes,
                width: self.width,
            });
        }
        decode(&self.buffer[..whole], self.width, out);
        self.buffer.copy_within(whole..self.pending, 0);
        self.pending -= whole;
        Ok(whole / self.width)
    }
}

/// Opens `path` (or stdin for `-`) as raw samples of `width` bytes.
pub(crate) fn open(path: &str, width: usize) -> Result<Box<dyn ChunkSource>, IoError> {
    let streamed = |reader: Box<dyn Read>, name: String| -> Box<dyn ChunkSource> {
        Box::new(StreamedRaw {
            reader,
            width,
            buffer: Vec::new(),
            pending: 0,
            total_bytes: 0,
            name,
        })
    };
    if path == "-" {
        return Ok(streamed(
            Box::new(io::stdin().lock()),
            "standard input".into(),
        ));
    }
    if Compression::of_path(path).0 != Compression::None {
        return Ok(streamed(open_reader(path)?, path.to_string()));
    }
    let file = File::open(path).map_err(|cause| IoError::Open {
        path: path.to_string(),
        cause,
    })?;
    let length = file
        .metadata()
        .map_err(|cause| IoError::Read {
            path: path.to_string(),
            cause,
        })?
        .len();
    if length % width as u64 != 0 {
        return Err(IoError::TruncatedFile {
            path: path.to_string(),
            bytes: length,
            width,
        });
    }
    if length == 0 {
        return Err(IoError::NoSamples {
            name: path.to_string(),
        });
    }
    // SAFETY: the map is read-only and private to this process; a file truncated by another
    // process while we read it would fault, which is the documented risk of memory mapping.
    let map = unsafe { Mmap::map(&file) }.map_err(|cause| IoError::Map {
        path: path.to_string(),
        cause,
    })?;
    Ok(Box::new(MappedRaw {
        map,
        width,
        position: 0,
    }))
}

/// A raw little-endian f64 file read in place through a read-only memory map: the samples
/// are the file's bytes, no copy of the record is made (see [`crate::map_f64`]).
pub struct MappedF64 {
    name: String,
    map: Mmap,
}

impl MappedF64 {
    /// The channel name (the file stem, as [`crate::load`] names it).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The samples as stored: neither checked finite nor scaled.
    pub fn samples(&self) -> &[f64] {
        // SAFETY: `mapped` checked that the map starts 8-byte aligned, that its length is a
        // whole number of samples and that the host is little-endian (the file's byte
        // order); every bit pattern is an f64; the map lives as long as the borrow.
        unsafe { std::slice::from_raw_parts(self.map.as_ptr().cast::<f64>(), self.map.len() / 8) }
    }
}

/// `path` mapped as f64 samples, or `None` when it cannot be read in place (not a file, not
/// a whole number of samples, unaligned, a big-endian host).
pub(crate) fn mapped(path: &str, name: String) -> Option<MappedF64> {
    if cfg!(target_endian = "big") {
        return None;
    }
    let file = File::open(path).ok()?;
    // SAFETY: as in `open`: read-only and private; a file truncated by another process while
    // it is read would fault, the documented risk of memory mapping. `populate` maps the
    // page-cache pages up front (one call instead of a fault per few pages).
    let map = unsafe { MmapOptions::new().populate().map(&file) }.ok()?;
    (map.len() % 8 == 0 && map.as_ptr().align_offset(8) == 0).then_some(MappedF64 { name, map })
}
