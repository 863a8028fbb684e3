//! A small, exact binary format for checkpoints: little-endian integers and the raw bits of
//! every f64, so that a resumed run continues bit-identically.

use nalgebra::Vector3;

/// Appends values to a byte buffer.
#[derive(Debug, Default)]
pub struct Writer {
    /// The bytes so far.
    pub bytes: Vec<u8>,
}

impl Writer {
    /// A u64.
    pub fn u64(&mut self, v: u64) {
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }
    /// An f64, by its bits.
    pub fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    /// A length-prefixed slice of f64.
    pub fn f64s(&mut self, v: &[f64]) {
        self.u64(v.len() as u64);
        v.iter().for_each(|x| self.f64(*x));
    }
    /// A length-prefixed slice of vectors.
    pub fn vecs(&mut self, v: &[Vector3<f64>]) {
        self.u64(v.len() as u64);
        for x in v {
            self.f64(x.x);
            self.f64(x.y);
            self.f64(x.z);
        }
    }
    /// A length-prefixed slice of integers (stored as u64).
    pub fn ints<T: Copy + Into<i64>>(&mut self, v: &[T]) {
        self.u64(v.len() as u64);
        v.iter().for_each(|x| self.u64((*x).into() as u64));
    }
    /// A length-prefixed string.
    pub fn str(&mut self, s: &str) {
        self.u64(s.len() as u64);
        self.bytes.extend_from_slice(s.as_bytes());
    }
}

/// Reads values back; every read checks the length and answers `None` past the end.
#[derive(Debug)]
pub struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    /// Reads from `bytes`.
    pub fn new(bytes: &'a [u8]) -> Self {
        Self { bytes, at: 0 }
    }
    /// Bytes not yet read.
    pub fn remaining(&self) -> usize {
        self.bytes.len() - self.at
    }
    /// A u64.
    pub fn u64(&mut self) -> Option<u64> {
        let b = self.bytes.get(self.at..self.at + 8)?;
        self.at += 8;
        Some(u64::from_le_bytes(b.try_into().ok()?))
    }
    /// An f64.
    pub fn f64(&mut self) -> Option<f64> {
        self.u64().map(f64::from_bits)
    }
    fn len(&mut self, item: usize) -> Option<usize> {
        let n = self.u64()? as usize;
        (n.checked_mul(item)? <= self.remaining()).then_some(n)
    }
    /// A slice of f64.
    pub fn f64s(&mut self) -> Option<Vec<f64>> {
        let n = self.len(8)?;
        (0..n).map(|_| self.f64()).collect()
    }
    /// A slice of vectors.
    pub fn vecs(&mut self) -> Option<Vec<Vector3<f64>>> {
        let n = self.len(24)?;
        (0..n)
            .map(|_| Some(Vector3::new(self.f64()?, self.f64()?, self.f64()?)))
            .collect()
    }
    /// A slice of integers.
    pub fn ints<T: TryFrom<i64>>(&mut self) -> Option<Vec<T>> {
        let n = self.len(8)?;
        (0..n)
            .map(|_| T::try_from(self.u64()? as i64).ok())
            .collect()
    }
    /// A string.
    pub fn str(&mut self) -> Option<String> {
        let n = self.len(1)?;
        let s = std::str::from_utf8(&self.bytes[self.at..self.at + n])
            .ok()?
            .to_string();
        self.at += n;
        Some(s)
    }
}
