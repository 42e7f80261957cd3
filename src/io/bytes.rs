//! A bounds-checked little-endian reader for the project's binary files: every read past the
//! end is a parse error naming the file and the byte, never a panic.

use crate::error::Place;
use crate::{Error, Result};
use std::path::Path;

/// Reads `bytes` of the file at `path` (the path only names errors).
pub struct ByteReader<'a> {
    bytes: &'a [u8],
    at: usize,
    path: &'a Path,
}

impl<'a> ByteReader<'a> {
    /// A reader at the start of `bytes`.
    pub fn new(bytes: &'a [u8], path: &'a Path) -> Self {
        ByteReader { bytes, at: 0, path }
    }

    /// A parse error at the current byte.
    pub fn error(&self, message: impl Into<String>) -> Error {
        Error::parse(
            self.path,
            Place::Entry(format!("byte {}", self.at)),
            message,
        )
    }

    /// The next `n` bytes.
    pub fn take(&mut self, n: usize) -> Result<&'a [u8]> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.bytes.len());
        let end = end.ok_or_else(|| self.error("file is truncated"))?;
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }

    /// A u8.
    pub fn u8(&mut self) -> Result<u8> {
        Ok(self.take(1)?[0])
    }

    /// A u16.
    pub fn u16(&mut self) -> Result<u16> {
        Ok(u16::from_le_bytes(
            self.take(2)?.try_into().expect("two bytes"),
        ))
    }

    /// A u32.
    pub fn u32(&mut self) -> Result<u32> {
        Ok(u32::from_le_bytes(
            self.take(4)?.try_into().expect("four bytes"),
        ))
    }

    /// An f32.
    pub fn f32(&mut self) -> Result<f32> {
        Ok(f32::from_le_bytes(
            self.take(4)?.try_into().expect("four bytes"),
        ))
    }

    /// A u32 count, refused above `limit` (a corrupt count must not allocate gigabytes).
    pub fn count(&mut self, limit: usize) -> Result<usize> {
        let n = self.u32()? as usize;
        if n > limit {
            return Err(self.error(format!("count {n} is implausible")));
        }
        Ok(n)
    }

    /// Checks a 6-byte magic and a u16 format version.
    pub fn header(&mut self, magic: &[u8; 6], version: u16, what: &str) -> Result<()> {
        if self.take(6)? != magic {
            return Err(Error::parse(
                self.path,
                Place::Whole,
                format!("not a {what} (bad magic)"),
            ));
        }
        let v = self.u16()?;
        if v != version {
            return Err(Error::parse(
                self.path,
                Place::Whole,
                format!("{what} format {v}, this build reads {version}"),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_and_refuses_past_the_end() {
        let bytes = [
            b'M', b'A', b'G', b'I', b'C', 0, 1, 0, 7, 0, 0, 0, 0, 0, 128, 63,
        ];
        let mut r = ByteReader::new(&bytes, Path::new("x.bin"));
        r.header(b"MAGIC\0", 1, "test file").unwrap();
        assert_eq!(r.count(10).unwrap(), 7);
        assert_eq!(r.f32().unwrap(), 1.0);
        assert!(matches!(r.u8(), Err(Error::Parse { .. })));
        let mut r = ByteReader::new(&bytes, Path::new("x.bin"));
        assert!(r.header(b"OTHER\0", 1, "test file").is_err());
        let mut r = ByteReader::new(&bytes, Path::new("x.bin"));
        assert!(r.header(b"MAGIC\0", 2, "test file").is_err());
    }
}
