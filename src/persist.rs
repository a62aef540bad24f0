//! State files: everything a run needs to go on, written so that a run saved half-way and loaded
//! again continues with the same bits as the unbroken run (`run --save-state`, `--load-state`).
//!
//! Layout (all integers and reals little-endian; reals as their IEEE-754 bits, so nothing is
//! rounded):
//!
//! | bytes | what |
//! | --- | --- |
//! | 16 | magic `grainlab-state\n\0` |
//! | 4 | format version (u32), [`FORMAT_VERSION`] |
//! | 8 + n | the grainlab version that wrote it (u64 length, UTF-8) |
//! | 8 + n | the kind of state, e.g. `silo` (u64 length, UTF-8) |
//! | 8 | payload length (u64) |
//! | n | payload: the scene's own fields, then the world's (see each type's [`Persist`] impl) |
//! | 8 | FNV-1a 64 checksum of every byte before it |
//!
//! A file of another format version, another kind, a damaged payload (checksum) or a truncated
//! one is refused with an error that says which. A file written by another grainlab version with
//! the same format version is read (the format version changes whenever the payload does).

use crate::error::{Error, Result};
use crate::math::{Real, Vec3, Vec3A};

/// The file's first bytes.
pub const MAGIC: &[u8; 16] = b"grainlab-state\n\0";
/// The version of the payload's layout; bumped whenever any [`Persist`] impl changes.
pub const FORMAT_VERSION: u32 = 3;

/// A value that writes itself to a state file and reads itself back bit for bit.
pub trait Persist: Sized {
    /// Appends the value.
    fn put(&self, w: &mut Writer);
    /// Reads a value written by [`Persist::put`].
    fn get(r: &mut Reader) -> Result<Self>;
}

/// The bytes of a payload being written.
#[derive(Default)]
pub struct Writer {
    buf: Vec<u8>,
}

impl Writer {
    /// Appends raw bytes.
    pub fn bytes(&mut self, b: &[u8]) {
        self.buf.extend_from_slice(b);
    }
    /// Appends a value.
    pub fn put<T: Persist>(&mut self, v: &T) {
        v.put(self);
    }
}

/// A payload being read; errors name the file and the field being read.
pub struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
    /// The field being read (for errors).
    pub field: &'static str,
}

impl<'a> Reader<'a> {
    /// A reader of a payload.
    pub fn new(buf: &'a [u8]) -> Reader<'a> {
        Reader { buf, pos: 0, field: "payload" }
    }
    /// Takes `n` raw bytes.
    pub fn take(&mut self, n: usize) -> Result<&'a [u8]> {
        if self.buf.len() - self.pos < n {
            return Err(Error::Scene(format!("state file truncated while reading `{}`", self.field)));
        }
        let s = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    /// Reads a value, naming `field` in any error.
    pub fn get<T: Persist>(&mut self, field: &'static str) -> Result<T> {
        self.field = field;
        T::get(self)
    }
    /// An error about the field being read.
    pub fn invalid(&self, what: &str) -> Error {
        Error::Scene(format!("state file damaged: `{}` {what}", self.field))
    }
    /// Whether every byte was read.
    pub fn finished(&self) -> bool {
        self.pos == self.buf.len()
    }
}

macro_rules! persist_le {
    ($($t:ty),*) => {$(
        impl Persist for $t {
            fn put(&self, w: &mut Writer) {
                w.bytes(&self.to_le_bytes());
            }
            fn get(r: &mut Reader) -> Result<Self> {
                let b = r.take(std::mem::size_of::<$t>())?;
                Ok(<$t>::from_le_bytes(b.try_into().expect("sized")))
            }
        }
    )*};
}
persist_le!(u8, u32, u64, f32, f64);

impl Persist for usize {
    fn put(&self, w: &mut Writer) {
        (*self as u64).put(w);
    }
    fn get(r: &mut Reader) -> Result<Self> {
        let v = u64::get(r)?;
        usize::try_from(v).map_err(|_| r.invalid("is too large for this machine"))
    }
}

impl Persist for bool {
    fn put(&self, w: &mut Writer) {
        (*self as u8).put(w);
    }
    fn get(r: &mut Reader) -> Result<Self> {
        match u8::get(r)? {
            0 => Ok(false),
            1 => Ok(true),
            _ => Err(r.invalid("is not a boolean")),
        }
    }
}

impl Persist for String {
    fn put(&self, w: &mut Writer) {
        self.len().put(w);
        w.bytes(self.as_bytes());
    }
    fn get(r: &mut Reader) -> Result<Self> {
        let n = usize::get(r)?;
        let b = r.take(n)?;
        String::from_utf8(b.to_vec()).map_err(|_| r.invalid("is not UTF-8"))
    }
}

impl<T: Persist> Persist for Option<T> {
    fn put(&self, w: &mut Writer) {
        self.is_some().put(w);
        if let Some(v) = self {
            v.put(w);
        }
    }
    fn get(r: &mut Reader) -> Result<Self> {
        Ok(if bool::get(r)? { Some(T::get(r)?) } else { None })
    }
}

impl<T: Persist> Persist for Vec<T> {
    fn put(&self, w: &mut Writer) {
        self.len().put(w);
        for v in self {
            v.put(w);
        }
    }
    fn get(r: &mut Reader) -> Result<Self> {
        let n = usize::get(r)?;
        // Each element takes at least one byte: a damaged length cannot make a huge allocation.
        if n > r.buf.len() - r.pos {
            return Err(r.invalid(&format!("claims {n} elements, more than the file holds")));
        }
        (0..n).map(|_| T::get(r)).collect()
    }
}

impl<T: Persist + Copy + Default, const N: usize> Persist for [T; N] {
    fn put(&self, w: &mut Writer) {
        for v in self {
            v.put(w);
        }
    }
    fn get(r: &mut Reader) -> Result<Self> {
        let mut a = [T::default(); N];
        for v in &mut a {
            *v = T::get(r)?;
        }
        Ok(a)
    }
}

impl<A: Persist, B: Persist> Persist for (A, B) {
    fn put(&self, w: &mut Writer) {
        self.0.put(w);
        self.1.put(w);
    }
    fn get(r: &mut Reader) -> Result<Self> {
        Ok((A::get(r)?, B::get(r)?))
    }
}

impl Persist for Vec3 {
    fn put(&self, w: &mut Writer) {
        self.to_array().put(w);
    }
    fn get(r: &mut Reader) -> Result<Self> {
        Ok(Vec3::from_array(<[Real; 3]>::get(r)?))
    }
}

impl Persist for Vec3A {
    fn put(&self, w: &mut Writer) {
        self.get().put(w);
    }
    fn get(r: &mut Reader) -> Result<Self> {
        Ok(Vec3A::new(Vec3::get(r)?))
    }
}

impl Persist for glam::Vec3 {
    fn put(&self, w: &mut Writer) {
        self.to_array().put(w);
    }
    fn get(r: &mut Reader) -> Result<Self> {
        Ok(glam::Vec3::from_array(<[f32; 3]>::get(r)?))
    }
}

impl Persist for glam::DMat3 {
    fn put(&self, w: &mut Writer) {
        self.to_cols_array().put(w);
    }
    fn get(r: &mut Reader) -> Result<Self> {
        Ok(glam::DMat3::from_cols_array(&<[Real; 9]>::get(r)?))
    }
}

/// Implements [`Persist`] for a struct field by field, in the order given; fields after `;` are
/// scratch, not written, and start from `Default` when read.
macro_rules! persist_fields {
    ($t:ident { $($f:ident),* $(; $($scratch:ident),*)? }) => {
        impl $crate::persist::Persist for $t {
            fn put(&self, w: &mut $crate::persist::Writer) {
                $(w.put(&self.$f);)*
            }
            fn get(r: &mut $crate::persist::Reader) -> $crate::error::Result<Self> {
                Ok($t { $($f: r.get(stringify!($f))?,)* $($($scratch: Default::default(),)*)? })
            }
        }
    };
}
pub(crate) use persist_fields;

/// Implements [`Persist`] for a field-less enum as one byte, its variant's place in the list
/// given (append new variants: the places are the file format); a byte of no variant is an error
/// that names the field and the valid places.
macro_rules! persist_enum {
    ($t:ident, $field:literal, [$($v:ident),+ $(,)?]) => {
        impl $crate::persist::Persist for $t {
            fn put(&self, w: &mut $crate::persist::Writer) {
                const ALL: &[$t] = &[$($t::$v),+];
                w.put(&(ALL.iter().position(|x| x == self).expect("every variant is listed") as u8));
            }
            fn get(r: &mut $crate::persist::Reader) -> $crate::error::Result<Self> {
                const ALL: &[$t] = &[$($t::$v),+];
                let k: u8 = r.get($field)?;
                ALL.get(k as usize).copied().ok_or_else(|| {
                    let names: Vec<String> = [$(stringify!($v)),+].iter().enumerate().map(|(i, n)| format!("{i} ({n})")).collect();
                    r.invalid(&format!("is {k}, not one of {}", names.join(", ")))
                })
            }
        }
    };
}
pub(crate) use persist_enum;

/// FNV-1a, 64 bits (Fowler, Noll & Vo): enough to catch a damaged or truncated file.
fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// A whole state file of `kind` around `payload`.
pub fn encode_file(kind: &str, payload: Writer) -> Vec<u8> {
    let mut w = Writer::default();
    w.bytes(MAGIC);
    w.put(&FORMAT_VERSION);
    w.put(&env!("CARGO_PKG_VERSION").to_string());
    w.put(&kind.to_string());
    w.put(&payload.buf.len());
    w.bytes(&payload.buf);
    let sum = fnv1a(&w.buf);
    w.put(&sum);
    w.buf
}

/// The payload of a state file of `kind`, after checking magic, version, kind and checksum;
/// `name` (the file's path) is named in errors.
pub fn decode_file<'a>(bytes: &'a [u8], kind: &str, name: &str) -> Result<Reader<'a>> {
    let err = |what: String| Error::Scene(format!("{name}: {what}"));
    if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        return Err(err("not a grainlab state file (it does not start with `grainlab-state`)".into()));
    }
    if bytes.len() < MAGIC.len() + 8 + 4 {
        return Err(err("state file truncated (no room for its header and checksum)".into()));
    }
    let (body, sum) = bytes.split_at(bytes.len() - 8);
    let mut r = Reader::new(&body[MAGIC.len()..]);
    let version: u32 = r.get("format version").map_err(|e| err(e.to_string()))?;
    if version != FORMAT_VERSION {
        return Err(err(format!(
            "state file format version {version}; this grainlab ({}) reads version {FORMAT_VERSION} only",
            env!("CARGO_PKG_VERSION")
        )));
    }
    let writer: String = r.get("grainlab version").map_err(|e| err(e.to_string()))?;
    // The header announces the payload's length: a file shorter than that was cut off (a copy
    // or a write that did not finish), which is told apart from a damaged one.
    let header = (|| -> Result<(String, usize, usize)> { Ok((r.get("kind")?, r.get("payload length")?, MAGIC.len() + r.pos)) })();
    if let Ok((_, n, at)) = &header {
        let whole = at.saturating_add(*n).saturating_add(8);
        if bytes.len() < whole {
            return Err(err(format!(
                "state file truncated: {} bytes of the {whole} its header announces (written by grainlab {writer})",
                bytes.len()
            )));
        }
    }
    let stored = u64::from_le_bytes(sum.try_into().expect("8 bytes"));
    if fnv1a(body) != stored {
        return Err(err(format!("state file damaged: its checksum does not match (written by grainlab {writer})")));
    }
    let (found, n, _) = header.map_err(|e| err(e.to_string()))?;
    if found != kind {
        return Err(err(format!("a state of a `{found}` run, not of a `{kind}` run")));
    }
    let payload = r.take(n).map_err(|e| err(e.to_string()))?;
    if !r.finished() {
        return Err(err("state file damaged: bytes after the payload".into()));
    }
    Ok(Reader::new(payload))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file() -> Vec<u8> {
        let mut w = Writer::default();
        w.put(&vec![Vec3::new(0.1, -2.5e-300, Real::MIN_POSITIVE)]);
        w.put(&Some(String::from("x0")));
        encode_file("silo", w)
    }

    #[test]
    fn values_come_back_bit_for_bit() {
        let bytes = file();
        let mut r = decode_file(&bytes, "silo", "f").unwrap();
        let v: Vec<Vec3> = r.get("v").unwrap();
        assert_eq!(v[0].to_array().map(f64::to_bits), [0.1f64, -2.5e-300, Real::MIN_POSITIVE].map(f64::to_bits));
        assert_eq!(r.get::<Option<String>>("s").unwrap().as_deref(), Some("x0"));
        assert!(r.finished());
    }

    #[test]
    fn damaged_truncated_foreign_and_other_version_files_are_refused_with_the_reason() {
        let good = file();
        let msg = |b: &[u8], kind: &str| decode_file(b, kind, "run.state").err().expect("refused").to_string();
        let mut flipped = good.clone();
        let k = good.len() - 12;
        flipped[k] ^= 1;
        assert!(msg(&flipped, "silo").contains("checksum does not match"), "{}", msg(&flipped, "silo"));
        let cut = msg(&good[..good.len() - 3], "silo");
        assert!(cut.contains(&format!("truncated: {} bytes of the {}", good.len() - 3, good.len())), "{cut}");
        assert!(msg(&good[..10], "silo").contains("not a grainlab state file"));
        assert!(msg(b"x y z r\n", "silo").contains("not a grainlab state file"));
        assert!(msg(&good, "drag").contains("a state of a `silo` run, not of a `drag` run"));
        let mut other = good.clone();
        other[16..20].copy_from_slice(&7u32.to_le_bytes());
        let m = msg(&other, "silo");
        assert!(m.contains("format version 7") && m.contains(&format!("reads version {FORMAT_VERSION} only")), "{m}");
        assert!(m.starts_with("run.state: "), "{m}");
    }

    #[test]
    fn a_damaged_length_cannot_allocate_beyond_the_file() {
        let mut w = Writer::default();
        w.put(&u64::MAX);
        let bytes = encode_file("silo", w);
        let mut r = decode_file(&bytes, "silo", "f").unwrap();
        let e = r.get::<Vec<Vec3>>("x").unwrap_err().to_string();
        assert!(e.contains("`x`"), "{e}");
    }
}
