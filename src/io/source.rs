//! Reading the source data of the importers from a zip archive (a wheel) or a folder.

use crate::error::Place;
use crate::{Error, Result};
use std::io::Read;
use std::path::{Path, PathBuf};

/// A set of named files: a zip archive or a folder.
pub trait FileSource {
    /// The bytes of member `name` (a `/`-separated path).
    fn read(&mut self, name: &str) -> Result<Vec<u8>>;
    /// Names of all members that start with `prefix`, sorted.
    fn list(&mut self, prefix: &str) -> Vec<String>;
    /// The archive or folder, for messages.
    fn origin(&self) -> &Path;
}

/// A folder on disk.
pub struct DirSource {
    root: PathBuf,
}

impl DirSource {
    /// A source rooted at `root`.
    pub fn new(root: impl Into<PathBuf>) -> Self {
        DirSource { root: root.into() }
    }
}

impl FileSource for DirSource {
    fn read(&mut self, name: &str) -> Result<Vec<u8>> {
        let p = self.root.join(name);
        std::fs::read(&p).map_err(|e| Error::io(p, e))
    }
    fn list(&mut self, prefix: &str) -> Vec<String> {
        let mut out = Vec::new();
        let mut stack = vec![self.root.clone()];
        while let Some(dir) = stack.pop() {
            let Ok(rd) = std::fs::read_dir(&dir) else {
                continue;
            };
            for e in rd.flatten() {
                let p = e.path();
                if p.is_dir() {
                    stack.push(p);
                } else if let Ok(rel) = p.strip_prefix(&self.root) {
                    let rel = rel.to_string_lossy().replace('\\', "/");
                    if rel.starts_with(prefix) {
                        out.push(rel);
                    }
                }
            }
        }
        out.sort();
        out
    }
    fn origin(&self) -> &Path {
        &self.root
    }
}

/// A zip archive (a Python wheel is one).
pub struct ZipSource {
    path: PathBuf,
    archive: zip::ZipArchive<std::fs::File>,
}

impl ZipSource {
    /// Opens the archive at `path`.
    pub fn open(path: &Path) -> Result<Self> {
        let f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
        let archive = zip::ZipArchive::new(f)
            .map_err(|e| Error::parse(path, Place::Whole, format!("not a zip archive: {e}")))?;
        Ok(ZipSource {
            path: path.to_path_buf(),
            archive,
        })
    }
}

impl FileSource for ZipSource {
    fn read(&mut self, name: &str) -> Result<Vec<u8>> {
        let path = self.path.clone();
        let mut f = self.archive.by_name(name).map_err(|e| {
            Error::parse(
                &path,
                Place::Entry(name.into()),
                format!("cannot open member: {e}"),
            )
        })?;
        let mut out = Vec::with_capacity(f.size() as usize);
        f.read_to_end(&mut out).map_err(|e| {
            Error::parse(
                &path,
                Place::Entry(name.into()),
                format!("cannot read member: {e}"),
            )
        })?;
        Ok(out)
    }
    fn list(&mut self, prefix: &str) -> Vec<String> {
        let mut v: Vec<String> = self
            .archive
            .file_names()
            .filter(|n| n.starts_with(prefix) && !n.ends_with('/'))
            .map(String::from)
            .collect();
        v.sort();
        v
    }
    fn origin(&self) -> &Path {
        &self.path
    }
}

/// Opens a folder as a [`DirSource`], anything else as a [`ZipSource`].
pub fn open_source(path: &Path) -> Result<Box<dyn FileSource>> {
    if path.is_dir() {
        Ok(Box::new(DirSource::new(path)))
    } else {
        Ok(Box::new(ZipSource::open(path)?))
    }
}
