//! A small NumPy `.npy` reader and writer for float32 arrays (format versions 1.0, 2.0, 3.0;
//! C order; little- or big-endian `f4`), with typed errors naming the file and what is wrong.
//!
//! Only what feature files need: `np.save("f.npy", x.astype(np.float32))`. Any other dtype,
//! Fortran order, a truncated or overlong data block is an [`ImportError::Field`].

use std::path::Path;

use super::error::ImportError;

/// The file's magic string.
const MAGIC: &[u8; 6] = b"\x93NUMPY";

/// A float32 array read from a `.npy` file.
///
/// # Shapes
/// `data.len()` is the product of `shape` (row-major, the last axis fastest).
#[derive(Clone, Debug, PartialEq)]
pub struct NpyArray {
    /// The array's shape.
    pub shape: Vec<usize>,
    /// The values, row-major.
    pub data: Vec<f32>,
}

/// Reads a float32 `.npy` file.
///
/// # Errors
/// [`ImportError::Io`] when the file cannot be read, [`ImportError::Field`] (naming the file
/// and the header field or data block) for anything [`parse_npy`] rejects.
pub fn read_npy(path: &Path) -> Result<NpyArray, ImportError> {
    let bytes = std::fs::read(path).map_err(|e| ImportError::io(path, e))?;
    parse_npy(&bytes, path)
}

/// Parses the bytes of a float32 `.npy` file; `path` names it in errors.
///
/// # Errors
/// [`ImportError::Field`]: a missing magic string, an unknown version, a header that is not a
/// dict with `descr`, `fortran_order` and `shape`, a dtype other than float32, Fortran order,
/// or a data block whose size is not the shape's.
pub fn parse_npy(bytes: &[u8], path: &Path) -> Result<NpyArray, ImportError> {
    let err = |field: &str, message: String| ImportError::field(path, field, message);
    if bytes.len() < 10 || &bytes[..6] != MAGIC {
        return Err(err(
            "magic",
            "not a .npy file (no \\x93NUMPY magic string)".into(),
        ));
    }
    let (header_len, start): (usize, usize) = match bytes[6] {
        1 => (usize::from(u16::from_le_bytes([bytes[8], bytes[9]])), 10),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        v => {
            return Err(err(
                "version",
                format!(
                    "format version {v}.{} (this reader knows 1, 2, 3)",
                    bytes[7]
                ),
            ));
        }
    };
    let end = start
        .checked_add(header_len)
        .filter(|&e| e <= bytes.len())
        .ok_or_else(|| {
            err(
                "header",
                format!(
                    "truncated: the header says {header_len} bytes, the file has {}",
                    bytes.len().saturating_sub(start)
                ),
            )
        })?;
    let header = std::str::from_utf8(&bytes[start..end])
        .map_err(|e| err("header", format!("not text: {e}")))?;
    let h = parse_header(header).map_err(|m| err("header", format!("{m} in {header:?}")))?;
    let little = match h.descr.as_str() {
        "<f4" => true,
        ">f4" => false,
        other => {
            return Err(err(
                "descr",
                format!(
                    "dtype {other:?}, expected float32 ('<f4'); save with \
                     np.save(path, x.astype(np.float32))"
                ),
            ));
        }
    };
    if h.fortran_order {
        return Err(err(
            "fortran_order",
            "Fortran-order array; save np.ascontiguousarray(x) instead".into(),
        ));
    }
    let count = h
        .shape
        .iter()
        .try_fold(1usize, |n, &d| n.checked_mul(d))
        .and_then(|n| n.checked_mul(4).map(|b| (n, b)));
    let data = &bytes[end..];
    let Some((_, size)) = count.filter(|&(_, b)| b == data.len()) else {
        return Err(err(
            "data",
            format!(
                "{} bytes of data, shape {:?} of float32 needs {}",
                data.len(),
                h.shape,
                count.map_or_else(|| "more than fit in memory".into(), |c| c.1.to_string())
            ),
        ));
    };
    let values = data[..size]
        .chunks_exact(4)
        .map(|c| {
            let b = [c[0], c[1], c[2], c[3]];
            if little {
                f32::from_le_bytes(b)
            } else {
                f32::from_be_bytes(b)
            }
        })
        .collect();
    Ok(NpyArray {
        shape: h.shape,
        data: values,
    })
}

/// The bytes of a version 1.0 float32 (`<f4`, C order) `.npy` file of `shape`.
///
/// # Errors
/// [`ImportError::Field`] when `data.len()` is not the product of `shape`; `path` names the
/// file in that error.
pub fn npy_bytes(shape: &[usize], data: &[f32], path: &Path) -> Result<Vec<u8>, ImportError> {
    let n = shape.iter().try_fold(1usize, |n, &d| n.checked_mul(d));
    if n != Some(data.len()) {
        return Err(ImportError::field(
            path,
            "data",
            format!("{} values for shape {shape:?}", data.len()),
        ));
    }
    let dims: Vec<String> = shape.iter().map(usize::to_string).collect();
    let tuple = match dims.len() {
        1 => format!("({},)", dims[0]),
        _ => format!("({})", dims.join(", ")),
    };
    let mut header = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': {tuple}, }}");
    // Magic (6) + version (2) + length (2) + header + newline is a multiple of 64.
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + 4 * data.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&[1, 0]);
    let len = u16::try_from(header.len())
        .map_err(|_| ImportError::field(path, "header", "shape too long for format 1.0"))?;
    out.extend_from_slice(&len.to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for v in data {
        out.extend_from_slice(&v.to_le_bytes());
    }
    Ok(out)
}

/// Writes a float32 `.npy` file (see [`npy_bytes`]) atomically.
///
/// # Errors
/// As [`npy_bytes`], or an I/O error naming the file.
pub fn write_npy(path: &Path, shape: &[usize], data: &[f32]) -> Result<(), ImportError> {
    let bytes = npy_bytes(shape, data, path)?;
    crate::store::write_file(path, &bytes)?;
    Ok(())
}

/// The three fields of a `.npy` header.
struct Header {
    descr: String,
    fortran_order: bool,
    shape: Vec<usize>,
}

/// Parses the header's Python dict literal: `{'descr': '<f4', 'fortran_order': False,
/// 'shape': (3, 4), }`.
fn parse_header(text: &str) -> Result<Header, String> {
    let mut p = Cursor {
        s: text.as_bytes(),
        i: 0,
    };
    let (mut descr, mut fortran, mut shape) = (None, None, None);
    p.expect(b'{')?;
    loop {
        p.skip_ws();
        if p.eat(b'}') {
            break;
        }
        let key = p.string()?;
        p.expect(b':')?;
        p.skip_ws();
        match key.as_str() {
            "descr" => descr = Some(p.string()?),
            "fortran_order" => fortran = Some(p.boolean()?),
            "shape" => shape = Some(p.tuple()?),
            other => return Err(format!("unknown key {other:?}")),
        }
        p.skip_ws();
        if !p.eat(b',') {
            p.expect(b'}')?;
            break;
        }
    }
    Ok(Header {
        descr: descr.ok_or("no 'descr'")?,
        fortran_order: fortran.ok_or("no 'fortran_order'")?,
        shape: shape.ok_or("no 'shape'")?,
    })
}

/// A position in the header text.
struct Cursor<'a> {
    s: &'a [u8],
    i: usize,
}

impl Cursor<'_> {
    fn skip_ws(&mut self) {
        while self.s.get(self.i).is_some_and(u8::is_ascii_whitespace) {
            self.i += 1;
        }
    }

    fn eat(&mut self, c: u8) -> bool {
        if self.s.get(self.i) == Some(&c) {
            self.i += 1;
            true
        } else {
            false
        }
    }

    fn expect(&mut self, c: u8) -> Result<(), String> {
        self.skip_ws();
        if self.eat(c) {
            Ok(())
        } else {
            Err(format!("expected '{}' at byte {}", char::from(c), self.i))
        }
    }

    /// A quoted string without escapes.
    fn string(&mut self) -> Result<String, String> {
        self.skip_ws();
        let q = match self.s.get(self.i) {
            Some(&q @ (b'\'' | b'"')) => q,
            _ => return Err(format!("expected a quoted string at byte {}", self.i)),
        };
        let from = self.i + 1;
        let len = self.s[from..]
            .iter()
            .position(|&c| c == q)
            .ok_or("unterminated string")?;
        self.i = from + len + 1;
        Ok(String::from_utf8_lossy(&self.s[from..from + len]).into_owned())
    }

    fn boolean(&mut self) -> Result<bool, String> {
        for (word, v) in [(&b"True"[..], true), (&b"False"[..], false)] {
            if self.s[self.i..].starts_with(word) {
                self.i += word.len();
                return Ok(v);
            }
        }
        Err(format!("expected True or False at byte {}", self.i))
    }

    /// `()`, `(3,)`, `(3, 4)`, `(3, 4,)`.
    fn tuple(&mut self) -> Result<Vec<usize>, String> {
        self.expect(b'(')?;
        let mut dims = Vec::new();
        loop {
            self.skip_ws();
            if self.eat(b')') {
                return Ok(dims);
            }
            let from = self.i;
            while self.s.get(self.i).is_some_and(u8::is_ascii_digit) {
                self.i += 1;
            }
            let digits = std::str::from_utf8(&self.s[from..self.i]).unwrap_or_default();
            dims.push(
                digits
                    .parse::<usize>()
                    .map_err(|_| format!("expected a dimension at byte {from}"))?,
            );
            self.skip_ws();
            if !self.eat(b',') {
                self.expect(b')')?;
                return Ok(dims);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> &'static Path {
        Path::new("f.npy")
    }

    #[test]
    fn round_trips_and_reads_numpy_headers() {
        let data: Vec<f32> = (0..12).map(|i| i as f32 * 0.5).collect();
        let bytes = npy_bytes(&[3, 4], &data, p()).unwrap();
        assert_eq!((bytes.len() - 48) % 64, 0, "header padded to 64 bytes");
        let a = parse_npy(&bytes, p()).unwrap();
        assert_eq!(a.shape, vec![3, 4]);
        assert_eq!(a.data, data);
        // What numpy 1.x writes for a 1-D big-endian array, version 2.0.
        let header = "{'descr': '>f4', 'fortran_order': False, 'shape': (2,), }   \n";
        let mut b = b"\x93NUMPY\x02\x00".to_vec();
        b.extend_from_slice(&(header.len() as u32).to_le_bytes());
        b.extend_from_slice(header.as_bytes());
        b.extend_from_slice(&1.5f32.to_be_bytes());
        b.extend_from_slice(&(-2.0f32).to_be_bytes());
        let a = parse_npy(&b, p()).unwrap();
        assert_eq!((a.shape, a.data), (vec![2], vec![1.5, -2.0]));
    }

    fn message(bytes: &[u8]) -> String {
        parse_npy(bytes, p()).unwrap_err().to_string()
    }

    #[test]
    fn bad_files_are_typed_errors_naming_the_field() {
        let good = npy_bytes(&[2, 3], &[0.0; 6], p()).unwrap();
        let m = message(&good[..good.len() - 1]);
        assert!(
            m.contains("f.npy: data: 23 bytes") && m.contains("needs 24"),
            "{m}"
        );
        let m = message(&[good.clone(), vec![0]].concat());
        assert!(m.contains("data: 25 bytes"), "{m}");
        let m = message(&good[..20]);
        assert!(m.contains("header: truncated"), "{m}");
        let replace = |b: &[u8], from: &str, to: &str| {
            let k = b
                .windows(from.len())
                .position(|w| w == from.as_bytes())
                .unwrap();
            [&b[..k], to.as_bytes(), &b[k + from.len()..]].concat()
        };
        let m = message(&replace(&good, "<f4", "<f8"));
        assert!(m.contains("descr: dtype \"<f8\", expected float32"), "{m}");
        let fortran = replace(&good, "False", "True ");
        assert!(message(&fortran).contains("fortran_order"));
        assert!(message(b"PK\x03\x04 not npy at all").contains("magic"));
        let with_header = |h: &str| {
            let mut b = b"\x93NUMPY\x01\x00".to_vec();
            b.extend_from_slice(&(h.len() as u16).to_le_bytes());
            b.extend_from_slice(h.as_bytes());
            b.extend_from_slice(&[0; 24]);
            b
        };
        let m = message(&with_header(
            "{'descr': '<f4', 'fortran_order': False, 'shape': (99999999999999999999, 3), }",
        ));
        assert!(m.contains("header: expected a dimension"), "{m}");
        let m = message(&with_header("{'descr': '<f4', 'shape': (2, 3)}"));
        assert!(m.contains("header: no 'fortran_order'"), "{m}");
        let m = message(&with_header(
            "{'descr': '<f4', 'fortran_order': False, 'shape': (4294967296, 4294967296, 3)}",
        ));
        assert!(m.contains("more than fit in memory"), "{m}");
    }
}
