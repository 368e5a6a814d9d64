//! CDR (XCDR1, as ROS 2 middlewares write it): a bounds-checked reader and a writer for the
//! 4-byte encapsulation header, both endiannesses and natural alignment measured from the end of
//! the header; plus a generic [`Value`] decode/encode driven by a compiled [`Layout`].
//!
//! Wire rules: primitives are aligned to their size (8 for 64-bit types); strings are a `u32`
//! length counting the terminating NUL, the bytes, then NUL; `wstring`s are a `u32` count of
//! characters followed by one `u32` per character; fixed arrays have no prefix; bounded and
//! unbounded sequences a `u32` element count. Every length is checked against the bytes left
//! before anything is allocated.

use super::schema::Prim;
use thiserror::Error;

/// Why a message could not be decoded (or encoded).
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CdrError {
    #[error("message of {len} bytes is shorter than the 4-byte CDR encapsulation header")]
    NoHeader { len: usize },
    #[error("encapsulation {0:#06x} ({1}) is not supported; only plain CDR (0x0000 big-endian, 0x0001 little-endian) is")]
    Encapsulation(u16, &'static str),
    #[error("at byte {offset}: needed {need} more byte(s) for {what}, only {left} left")]
    Eof {
        offset: usize,
        need: usize,
        left: usize,
        what: &'static str,
    },
    #[error("at byte {offset}: {what} claims {count} element(s), more than the {left} byte(s) left could hold")]
    Length {
        offset: usize,
        count: u64,
        left: usize,
        what: &'static str,
    },
    #[error("at byte {offset}: {what}")]
    Invalid { offset: usize, what: String },
    #[error("{0} byte(s) left over after the message: it does not match its schema")]
    Trailing(usize),
    #[error("value does not match the schema: {0}")]
    Shape(String),
}

/// Size of the encapsulation header.
pub const HEADER_LEN: usize = 4;

/// Reads the encapsulation header; returns whether the body is little-endian.
pub fn parse_header(msg: &[u8]) -> Result<bool, CdrError> {
    if msg.len() < HEADER_LEN {
        return Err(CdrError::NoHeader { len: msg.len() });
    }
    match u16::from_be_bytes([msg[0], msg[1]]) {
        0x0000 => Ok(false),
        0x0001 => Ok(true),
        id @ (0x0002 | 0x0003) => Err(CdrError::Encapsulation(id, "PL_CDR, parameter list")),
        id @ (0x0006 | 0x0007) => Err(CdrError::Encapsulation(id, "CDR2 / XCDR2")),
        id @ (0x0008 | 0x0009) => Err(CdrError::Encapsulation(id, "D_CDR2, delimited XCDR2")),
        id @ (0x000a | 0x000b) => Err(CdrError::Encapsulation(id, "PL_CDR2, parameter list XCDR2")),
        id => Err(CdrError::Encapsulation(id, "unknown")),
    }
}

/// A cursor over a CDR body (the bytes after the encapsulation header).
#[derive(Clone, Debug)]
pub struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
    le: bool,
}

impl<'a> Reader<'a> {
    /// A reader over a whole message (header included).
    pub fn new(msg: &'a [u8]) -> Result<Self, CdrError> {
        let le = parse_header(msg)?;
        Ok(Reader {
            buf: &msg[HEADER_LEN..],
            pos: 0,
            le,
        })
    }

    /// Offset in the message (header included), for error messages.
    pub fn offset(&self) -> usize {
        self.pos + HEADER_LEN
    }

    /// Bytes left.
    #[inline]
    pub fn left(&self) -> usize {
        self.buf.len() - self.pos
    }

    /// Position in the body modulo 8 (what alignment depends on).
    #[inline]
    pub fn residue(&self) -> usize {
        self.pos & 7
    }

    /// Whether the body is little-endian.
    #[inline]
    pub fn little_endian(&self) -> bool {
        self.le
    }

    /// Takes the next `n` bytes as they are (a block of fixed-size fields).
    #[inline]
    pub fn take_block(&mut self, n: usize) -> Result<&'a [u8], CdrError> {
        self.take(n, "fixed-size fields")
    }

    /// Position in the body, to [`Reader::rewind`] to.
    #[inline(always)]
    pub fn position(&self) -> usize {
        self.pos
    }

    /// Goes back to a position taken by [`Reader::position`].
    #[inline(always)]
    pub fn rewind(&mut self, pos: usize) {
        self.pos = pos.min(self.buf.len());
    }

    // The fast path: `None` instead of a described error (the caller rewinds and reads again
    // with the checked methods to say what is wrong). The position is undefined after `None`.

    /// The next `n` bytes.
    #[inline(always)]
    pub fn try_take(&mut self, n: usize) -> Option<&'a [u8]> {
        let end = self.pos.checked_add(n)?;
        let s = self.buf.get(self.pos..end)?;
        self.pos = end;
        Some(s)
    }

    /// Moves to the next multiple of `n` (a power of two).
    #[inline(always)]
    pub fn try_align(&mut self, n: usize) -> Option<()> {
        let p = (self.pos + n - 1) & !(n - 1);
        (p <= self.buf.len()).then(|| self.pos = p)
    }

    /// An aligned `u32`.
    #[inline(always)]
    pub fn try_u32(&mut self) -> Option<u32> {
        self.try_align(4)?;
        let b: [u8; 4] = self.try_take(4)?.try_into().ok()?;
        Some(if self.le {
            u32::from_le_bytes(b)
        } else {
            u32::from_be_bytes(b)
        })
    }

    /// Fails unless at most 3 padding bytes are left.
    pub fn finish(&self) -> Result<(), CdrError> {
        match self.left() {
            0..=3 => Ok(()),
            n => Err(CdrError::Trailing(n)),
        }
    }

    #[inline]
    fn take(&mut self, n: usize, what: &'static str) -> Result<&'a [u8], CdrError> {
        if self.left() < n {
            return Err(CdrError::Eof {
                offset: self.offset(),
                need: n,
                left: self.left(),
                what,
            });
        }
        let s = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    /// Moves to the next multiple of `n` (a power of two).
    #[inline]
    pub fn align(&mut self, n: usize) -> Result<(), CdrError> {
        let p = (self.pos + n - 1) & !(n - 1);
        if p > self.buf.len() {
            return Err(CdrError::Eof {
                offset: self.offset(),
                need: p - self.pos,
                left: self.left(),
                what: "alignment padding",
            });
        }
        self.pos = p;
        Ok(())
    }

    #[inline]
    fn bytes<const N: usize>(&mut self, what: &'static str) -> Result<[u8; N], CdrError> {
        self.align(N)?;
        let s = self.take(N, what)?;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        if !self.le {
            a.reverse();
        }
        Ok(a)
    }

    #[inline]
    pub fn u8(&mut self) -> Result<u8, CdrError> {
        Ok(self.take(1, "a byte")?[0])
    }
    #[inline]
    pub fn u16(&mut self) -> Result<u16, CdrError> {
        self.bytes::<2>("a 16-bit value").map(u16::from_le_bytes)
    }
    #[inline]
    pub fn u32(&mut self) -> Result<u32, CdrError> {
        self.bytes::<4>("a 32-bit value").map(u32::from_le_bytes)
    }
    #[inline]
    pub fn u64(&mut self) -> Result<u64, CdrError> {
        self.bytes::<8>("a 64-bit value").map(u64::from_le_bytes)
    }

    /// Reads one primitive as f64 (integers exactly up to 2^53).
    #[inline]
    pub fn prim_f64(&mut self, p: Prim) -> Result<f64, CdrError> {
        Ok(match p {
            Prim::Bool | Prim::Byte | Prim::Char | Prim::U8 => self.u8()? as f64,
            Prim::I8 => self.u8()? as i8 as f64,
            Prim::I16 => self.u16()? as i16 as f64,
            Prim::U16 => self.u16()? as f64,
            Prim::I32 => self.u32()? as i32 as f64,
            Prim::U32 => self.u32()? as f64,
            Prim::I64 => self.u64()? as i64 as f64,
            Prim::U64 => self.u64()? as f64,
            Prim::F32 => f32::from_bits(self.u32()?) as f64,
            Prim::F64 => f64::from_bits(self.u64()?),
        })
    }

    /// Skips `n` primitives of one type (a fixed array or a sequence body).
    #[inline]
    pub fn skip_prims(&mut self, p: Prim, n: usize) -> Result<(), CdrError> {
        if n == 0 {
            return Ok(());
        }
        self.align(p.size())?;
        let bytes = n.saturating_mul(p.size());
        self.take(bytes, "array elements").map(|_| ())
    }

    /// Reads a sequence length and checks that `count * min_elem` bytes are left.
    #[inline]
    pub fn seq_len(&mut self, min_elem: usize, what: &'static str) -> Result<usize, CdrError> {
        let at = self.offset();
        let n = self.u32()? as usize;
        self.check_count(n, min_elem, at, what)?;
        Ok(n)
    }

    /// Checks that `n` elements of at least `min_elem` bytes fit in what is left.
    #[inline]
    pub fn check_count(
        &self,
        n: usize,
        min_elem: usize,
        at: usize,
        what: &'static str,
    ) -> Result<(), CdrError> {
        if n.saturating_mul(min_elem.max(1)) > self.left() {
            return Err(CdrError::Length {
                offset: at,
                count: n as u64,
                left: self.left(),
                what,
            });
        }
        Ok(())
    }

    /// Reads a string's bytes (without the NUL).
    pub fn str_bytes(&mut self) -> Result<&'a [u8], CdrError> {
        let at = self.offset();
        let n = self.seq_len(1, "a string")?;
        if n == 0 {
            return Ok(&[]);
        }
        let s = self.take(n, "string bytes")?;
        match s.split_last() {
            Some((0, body)) => Ok(body),
            _ => Err(CdrError::Invalid {
                offset: at,
                what: "string is not NUL-terminated".into(),
            }),
        }
    }

    /// Skips a string (or wstring).
    #[inline]
    pub fn skip_str(&mut self, wide: bool) -> Result<(), CdrError> {
        if wide {
            let n = self.seq_len(4, "a wstring")?;
            self.take(n * 4, "wstring characters").map(|_| ())
        } else {
            self.str_bytes().map(|_| ())
        }
    }

    /// Reads a UTF-8 string.
    pub fn string(&mut self) -> Result<String, CdrError> {
        let at = self.offset();
        let b = self.str_bytes()?;
        std::str::from_utf8(b)
            .map(str::to_string)
            .map_err(|_| CdrError::Invalid {
                offset: at,
                what: "string is not valid UTF-8".into(),
            })
    }

    /// Reads a wstring (u32 count, one u32 code point per character).
    pub fn wstring(&mut self) -> Result<String, CdrError> {
        let at = self.offset();
        let n = self.seq_len(4, "a wstring")?;
        let mut s = String::with_capacity(n);
        for _ in 0..n {
            let c = char::from_u32(self.u32()?).ok_or_else(|| CdrError::Invalid {
                offset: at,
                what: "wstring holds an invalid character".into(),
            })?;
            s.push(c);
        }
        Ok(s)
    }
}

/// A CDR writer (header included), little- or big-endian.
#[derive(Clone, Debug)]
pub struct Writer {
    buf: Vec<u8>,
    le: bool,
}

impl Writer {
    /// A writer that has written the encapsulation header.
    pub fn new(little_endian: bool) -> Self {
        Self::with_buffer(Vec::with_capacity(256), little_endian)
    }

    /// Reuses `buf` (cleared).
    pub fn with_buffer(mut buf: Vec<u8>, little_endian: bool) -> Self {
        buf.clear();
        buf.extend_from_slice(&[0, u8::from(little_endian), 0, 0]);
        Writer {
            buf,
            le: little_endian,
        }
    }

    /// The message bytes.
    pub fn into_bytes(self) -> Vec<u8> {
        self.buf
    }

    /// The message bytes so far.
    pub fn bytes(&self) -> &[u8] {
        &self.buf
    }

    fn align(&mut self, n: usize) {
        let pos = self.buf.len() - HEADER_LEN;
        let pad = (n - pos % n) % n;
        self.buf.extend(std::iter::repeat_n(0u8, pad));
    }

    fn put<const N: usize>(&mut self, mut le_bytes: [u8; N]) {
        self.align(N);
        if !self.le {
            le_bytes.reverse();
        }
        self.buf.extend_from_slice(&le_bytes);
    }

    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    pub fn u16(&mut self, v: u16) {
        self.put(v.to_le_bytes());
    }
    pub fn u32(&mut self, v: u32) {
        self.put(v.to_le_bytes());
    }
    pub fn i32(&mut self, v: i32) {
        self.put(v.to_le_bytes());
    }
    pub fn u64(&mut self, v: u64) {
        self.put(v.to_le_bytes());
    }
    pub fn f64(&mut self, v: f64) {
        self.put(v.to_le_bytes());
    }
    pub fn f32(&mut self, v: f32) {
        self.put(v.to_le_bytes());
    }

    /// A string: length with NUL, bytes, NUL.
    pub fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }

    /// A wstring: character count, one u32 per character.
    pub fn wstring(&mut self, s: &str) {
        self.u32(s.chars().count() as u32);
        for c in s.chars() {
            self.u32(c as u32);
        }
    }

    /// A sequence length.
    pub fn seq_len(&mut self, n: usize) {
        self.u32(n as u32);
    }
}

pub use super::value::{decode_value, encode_value, min_size, Value};

#[cfg(test)]
mod tests {
    use super::super::schema::compile_text;
    use super::*;

    #[test]
    fn header_variants() {
        assert_eq!(parse_header(&[0, 1, 0, 0]), Ok(true));
        assert_eq!(parse_header(&[0, 0, 0, 0]), Ok(false));
        assert!(matches!(
            parse_header(&[0, 3, 0, 0]),
            Err(CdrError::Encapsulation(3, _))
        ));
        assert!(matches!(
            parse_header(&[0, 1]),
            Err(CdrError::NoHeader { len: 2 })
        ));
    }

    #[test]
    fn alignment_is_relative_to_the_body() {
        let l = compile_text("a/msg/A", "uint8 a\nfloat64 b\nstring s\nint16[] v\n").unwrap();
        let v = Value::Struct(vec![
            Value::U8(7),
            Value::F64(1.5),
            Value::Str("hi".into()),
            Value::Array(vec![Value::I16(-2), Value::I16(3)]),
        ]);
        let le = encode_value(&l, &v, true).unwrap();
        // header 4, u8 at 4, pad to body offset 8 -> byte 12, f64 12..20, str len 20..24, "hi\0",
        // seq len aligned to 4 -> 28..32, two i16 32..36.
        assert_eq!(le.len(), 36);
        assert_eq!(&le[12..20], &1.5f64.to_le_bytes());
        assert_eq!(decode_value(&l, &le).unwrap(), v);
        let be = encode_value(&l, &v, false).unwrap();
        assert_eq!(&be[12..20], &1.5f64.to_be_bytes());
        assert_eq!(decode_value(&l, &be).unwrap(), v);
    }

    #[test]
    fn huge_length_prefix_fails_fast() {
        let l = compile_text("a/msg/A", "float64[] v\n").unwrap();
        let mut msg = vec![0, 1, 0, 0];
        msg.extend_from_slice(&u32::MAX.to_le_bytes());
        assert!(matches!(
            decode_value(&l, &msg),
            Err(CdrError::Length { .. })
        ));
        let l = compile_text("a/msg/A", "string s\n").unwrap();
        assert!(matches!(
            decode_value(&l, &msg),
            Err(CdrError::Length { .. })
        ));
    }

    #[test]
    fn bad_strings_and_trailing_bytes() {
        let l = compile_text("a/msg/A", "string s\n").unwrap();
        let mut w = Writer::new(true);
        w.u32(3);
        w.u8(b'a');
        w.u8(b'b');
        w.u8(b'c');
        assert!(matches!(
            decode_value(&l, w.bytes()),
            Err(CdrError::Invalid { .. })
        ));
        let mut w = Writer::new(true);
        w.string("ok");
        w.u64(0);
        assert!(matches!(
            decode_value(&l, w.bytes()),
            Err(CdrError::Trailing(_))
        ));
    }
}
