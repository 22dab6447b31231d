//! A focused reader of MATLAB level-5 MAT-files (little-endian): numeric arrays and cell arrays of them, in
//! plain or zlib-compressed (`miCOMPRESSED`) elements — what the Victoria Park files hold, and no more.
//!
//! Why not a MAT-file crate: tried against the real files, `matfile` 0.5 reads the numeric arrays but skips
//! cell arrays (the tree detections are one); `matreader` 0.1 rejects the file that holds the cell array; `matrw`
//! 0.1.4 reads all three files, but panics (an `unwrap` on the inflate error) on every truncated or corrupted
//! compressed element we tried, and a reader here must answer bad input with an error, never a panic.
//!
//! The format (MathWorks, "MAT-File Format", level 5): a 128-byte header (text, subsystem offset, version
//! `0x0100`, endian indicator `IM`), then data elements. Each element is an 8-byte tag `(type: u32, bytes: u32)`
//! and its data, padded to 8 bytes; a *small* element packs `(bytes << 16 | type)` and up to 4 bytes of data into
//! the 8 bytes of the tag. `miCOMPRESSED` (15) holds one zlib stream that inflates to one element, and is not
//! padded. `miMATRIX` (14) holds sub-elements: array flags (class in the low byte, complex bit 0x800), the
//! dimensions (`miINT32`), the name (`miINT8`), then for a numeric class the real (and imaginary) part, stored in
//! any numeric type (MATLAB writes integer-valued doubles as `miINT32` to save room), and for a cell array one
//! `miMATRIX` per cell, in column-major order. Values are returned as `f64`, column-major.
//!
//! Bounded: every length is checked against the bytes actually present before anything is allocated, an inflated
//! element may hold at most [`MAX_FILE_BYTES`], and cells nest at most [`MAX_DEPTH`] deep.

use std::io::Read;

use flate2::read::ZlibDecoder;

use crate::DatasetError;
use crate::file::MAX_FILE_BYTES;

/// The deepest nesting of cell arrays read (the data nest one level).
pub(crate) const MAX_DEPTH: usize = 8;

const HEADER_BYTES: usize = 128;
const MI_MATRIX: u32 = 14;
const MI_COMPRESSED: u32 = 15;
const CLASS_CELL: u8 = 1;
const COMPLEX_FLAG: u32 = 0x800;

/// A MATLAB array, as far as this reader understands it.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Array {
    /// A real numeric array (any numeric class), values column-major.
    Numeric { dims: Vec<usize>, values: Vec<f64> },
    /// A cell array, cells column-major.
    Cell { dims: Vec<usize>, cells: Vec<Array> },
    /// A class this reader does not read (struct, char, sparse, object, complex numbers): named in errors when
    /// a caller asks for it.
    Unsupported { class: &'static str },
}

/// A top-level variable of a MAT-file.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Variable {
    pub name: String,
    pub array: Array,
}

/// Parses a whole MAT-file. Errors name `file` and say where (the byte offset, the variable when known).
pub(crate) fn parse(bytes: &[u8], file: &str) -> Result<Vec<Variable>, DatasetError> {
    let fail = |message: String| DatasetError::new(file, 0, message);
    if bytes.len() < HEADER_BYTES {
        return Err(fail(format!(
            "not a MAT-file: {} bytes, shorter than the 128-byte header",
            bytes.len()
        )));
    }
    if !bytes.starts_with(b"MATLAB 5.0 MAT-file") {
        return Err(fail(
            "not a level-5 MAT-file: the header does not begin with `MATLAB 5.0 MAT-file`".into(),
        ));
    }
    match &bytes[126..128] {
        b"IM" => {}
        b"MI" => {
            return Err(fail(
                "a big-endian MAT-file: only little-endian is read".into(),
            ));
        }
        _ => {
            return Err(fail(
                "not a MAT-file: no endian indicator at bytes 126-127".into(),
            ));
        }
    }
    let version = u16::from_le_bytes([bytes[124], bytes[125]]);
    if version != 0x0100 {
        return Err(fail(format!(
            "MAT-file version {version:#06x}: only level 5 (0x0100) is read"
        )));
    }
    let mut variables = Vec::new();
    let mut at = HEADER_BYTES;
    while at < bytes.len() {
        let tag = Tag::read(bytes, at).map_err(|e| fail(format!("element at byte {at}: {e}")))?;
        let (variable, next) = match tag.kind {
            MI_COMPRESSED => {
                let inflated = inflate(tag.data)
                    .map_err(|e| fail(format!("compressed element at byte {at}: {e}")))?;
                let inner = Tag::read(&inflated, 0).map_err(|e| {
                    fail(format!(
                        "compressed element at byte {at}, once inflated: {e}"
                    ))
                })?;
                if inner.kind != MI_MATRIX {
                    return Err(fail(format!(
                        "compressed element at byte {at} holds an element of type {}, expected a matrix (14)",
                        inner.kind
                    )));
                }
                let variable = matrix(inner.data, 0)
                    .map_err(|e| fail(format!("compressed element at byte {at}: {e}")))?;
                // Compressed elements are not padded.
                (variable, at + 8 + tag.data.len())
            }
            MI_MATRIX => {
                let variable =
                    matrix(tag.data, 0).map_err(|e| fail(format!("element at byte {at}: {e}")))?;
                (variable, tag.next)
            }
            other => {
                return Err(fail(format!(
                    "element at byte {at} is of type {other}, expected a matrix (14) or a compressed element (15)"
                )));
            }
        };
        variables.push(variable);
        at = next;
    }
    Ok(variables)
}

/// One element: its type, its data and where the next element starts.
struct Tag<'a> {
    kind: u32,
    data: &'a [u8],
    next: usize,
}

impl<'a> Tag<'a> {
    fn read(bytes: &'a [u8], at: usize) -> Result<Self, String> {
        let word = |offset: usize| -> Result<u32, String> {
            let end = at + offset + 4;
            let b = bytes.get(at + offset..end).ok_or_else(|| {
                format!(
                    "cut short: {} bytes left, an element tag needs 8",
                    bytes.len() - at.min(bytes.len())
                )
            })?;
            Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        };
        let first = word(0)?;
        word(4)?;
        if first >> 16 != 0 {
            let size = (first >> 16) as usize;
            if size > 4 {
                return Err(format!(
                    "a small element claims {size} bytes, at most 4 fit"
                ));
            }
            return Ok(Self {
                kind: first & 0xffff,
                data: &bytes[at + 4..at + 4 + size],
                next: at + 8,
            });
        }
        let size = word(4)? as usize;
        let start = at + 8;
        let data = bytes.get(start..start + size).ok_or_else(|| {
            format!(
                "cut short: the element claims {size} bytes, {} are left",
                bytes.len() - start
            )
        })?;
        Ok(Self {
            kind: first,
            data,
            // Padding to 8 bytes may be missing after the last element.
            next: (start + size.div_ceil(8) * 8)
                .min(bytes.len())
                .max(start + size),
        })
    }
}

/// Inflates one zlib stream (checksum checked), at most [`MAX_FILE_BYTES`].
fn inflate(data: &[u8]) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    ZlibDecoder::new(data)
        .take(MAX_FILE_BYTES + 1)
        .read_to_end(&mut out)
        .map_err(|e| format!("cannot inflate it (corrupt or cut short): {e}"))?;
    if out.len() as u64 > MAX_FILE_BYTES {
        return Err(format!("it inflates to more than {MAX_FILE_BYTES} bytes"));
    }
    Ok(out)
}

/// The sub-elements of one `miMATRIX`, in order.
struct SubElements<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> SubElements<'a> {
    fn next(&mut self, what: &str) -> Result<Tag<'a>, String> {
        if self.at >= self.bytes.len() {
            return Err(format!("the matrix ends before its {what}"));
        }
        let tag = Tag::read(self.bytes, self.at).map_err(|e| format!("its {what}: {e}"))?;
        self.at = tag.next;
        Ok(tag)
    }
}

/// One `miMATRIX` element's data: flags, dimensions, name, then the values or the cells.
fn matrix(bytes: &[u8], depth: usize) -> Result<Variable, String> {
    if bytes.is_empty() {
        // MATLAB writes an empty cell as a matrix element of no bytes.
        return Ok(Variable {
            name: String::new(),
            array: Array::Numeric {
                dims: vec![0, 0],
                values: Vec::new(),
            },
        });
    }
    let mut sub = SubElements { bytes, at: 0 };
    let flags = sub.next("array flags")?;
    if flags.data.len() < 4 {
        return Err("its array flags are shorter than 4 bytes".into());
    }
    let flags = u32::from_le_bytes([flags.data[0], flags.data[1], flags.data[2], flags.data[3]]);
    let class = (flags & 0xff) as u8;
    let dims_tag = sub.next("dimensions")?;
    if dims_tag.kind != 5 || dims_tag.data.len() < 8 || !dims_tag.data.len().is_multiple_of(4) {
        return Err("its dimensions are not two or more int32 values".into());
    }
    let dims = dims_tag
        .data
        .chunks_exact(4)
        .map(|c| {
            let d = i32::from_le_bytes([c[0], c[1], c[2], c[3]]);
            usize::try_from(d).map_err(|_| format!("a negative dimension ({d})"))
        })
        .collect::<Result<Vec<usize>, String>>()?;
    let count = dims
        .iter()
        .try_fold(1usize, |n, &d| n.checked_mul(d))
        .ok_or("its dimensions overflow")?;
    let name_tag = sub.next("name")?;
    let name = String::from_utf8_lossy(name_tag.data).into_owned();
    let named = |e: String| {
        if name.is_empty() {
            e
        } else {
            format!("variable `{name}`: {e}")
        }
    };
    let array = match class {
        CLASS_CELL => {
            if depth >= MAX_DEPTH {
                return Err(named(format!("cells nested deeper than {MAX_DEPTH}")));
            }
            // Each cell takes at least a tag: refuse a count the bytes cannot hold before allocating for it.
            if count > (bytes.len() - sub.at) / 8 {
                return Err(named(format!(
                    "{count} cells announced, the element holds at most {}",
                    (bytes.len() - sub.at) / 8
                )));
            }
            let mut cells = Vec::with_capacity(count);
            for k in 0..count {
                let tag = sub
                    .next(&format!("cell {} of {count}", k + 1))
                    .map_err(&named)?;
                if tag.kind != MI_MATRIX {
                    return Err(named(format!(
                        "cell {} of {count} is an element of type {}, expected a matrix (14)",
                        k + 1,
                        tag.kind
                    )));
                }
                let cell = matrix(tag.data, depth + 1)
                    .map_err(|e| named(format!("cell {} of {count}: {e}", k + 1)))?;
                cells.push(cell.array);
            }
            Array::Cell { dims, cells }
        }
        6..=15 if flags & COMPLEX_FLAG != 0 => Array::Unsupported {
            class: "complex numeric",
        },
        6..=15 => {
            let real = sub.next("real part").map_err(&named)?;
            let values = numbers(real.kind, real.data).map_err(&named)?;
            if values.len() != count {
                return Err(named(format!(
                    "{} values for dimensions {dims:?} ({count} expected)",
                    values.len()
                )));
            }
            Array::Numeric { dims, values }
        }
        2 => Array::Unsupported { class: "struct" },
        3 => Array::Unsupported { class: "object" },
        4 => Array::Unsupported { class: "char" },
        5 => Array::Unsupported { class: "sparse" },
        other => return Err(named(format!("unknown array class {other}"))),
    };
    Ok(Variable { name, array })
}

/// The values of a numeric data element as `f64`.
fn numbers(kind: u32, data: &[u8]) -> Result<Vec<f64>, String> {
    fn each<const N: usize>(data: &[u8], f: impl Fn([u8; N]) -> f64) -> Result<Vec<f64>, String> {
        if !data.len().is_multiple_of(N) {
            return Err(format!(
                "{} bytes of data, not a multiple of {N}",
                data.len()
            ));
        }
        Ok(data
            .chunks_exact(N)
            .map(|c| {
                let mut b = [0u8; N];
                b.copy_from_slice(c);
                f(b)
            })
            .collect())
    }
    match kind {
        1 => each::<1>(data, |b| f64::from(i8::from_le_bytes(b))),
        2 => each::<1>(data, |b| f64::from(b[0])),
        3 => each::<2>(data, |b| f64::from(i16::from_le_bytes(b))),
        4 => each::<2>(data, |b| f64::from(u16::from_le_bytes(b))),
        5 => each::<4>(data, |b| f64::from(i32::from_le_bytes(b))),
        6 => each::<4>(data, |b| f64::from(u32::from_le_bytes(b))),
        7 => each::<4>(data, |b| f64::from(f32::from_le_bytes(b))),
        9 => each::<8>(data, f64::from_le_bytes),
        // 64-bit integers beyond 2^53 lose their last digits, as in MATLAB's double().
        12 => each::<8>(data, |b| i64::from_le_bytes(b) as f64),
        13 => each::<8>(data, |b| u64::from_le_bytes(b) as f64),
        other => Err(format!("data of type {other}, expected a numeric type")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tag and its data, padded.
    fn element(kind: u32, data: &[u8]) -> Vec<u8> {
        let mut out = kind.to_le_bytes().to_vec();
        out.extend((data.len() as u32).to_le_bytes());
        out.extend(data);
        out.resize(out.len().div_ceil(8) * 8, 0);
        out
    }

    fn header() -> Vec<u8> {
        let mut h = b"MATLAB 5.0 MAT-file, test".to_vec();
        h.resize(124, b' ');
        h.extend([0x00, 0x01, b'I', b'M']);
        h
    }

    fn double_matrix(name: &str, rows: i32, cols: i32, values: &[f64]) -> Vec<u8> {
        let mut body = element(6, &[6, 0, 0, 0, 0, 0, 0, 0]);
        body.extend(element(
            5,
            &[rows.to_le_bytes(), cols.to_le_bytes()].concat(),
        ));
        body.extend(element(1, name.as_bytes()));
        let data: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        body.extend(element(9, &data));
        element(MI_MATRIX, &body)
    }

    #[test]
    fn a_double_matrix_and_a_small_name_element_read_back() {
        let mut file = header();
        file.extend(double_matrix("ab", 2, 1, &[1.5, -2.0]));
        let vars = parse(&file, "t.mat").unwrap();
        assert_eq!(vars.len(), 1);
        assert_eq!(vars[0].name, "ab");
        assert_eq!(
            vars[0].array,
            Array::Numeric {
                dims: vec![2, 1],
                values: vec![1.5, -2.0]
            }
        );
    }

    #[test]
    fn a_count_the_data_cannot_hold_is_an_error() {
        let mut file = header();
        file.extend(double_matrix("x", 3, 1, &[1.0, 2.0]));
        let err = parse(&file, "t.mat").unwrap_err();
        assert!(
            err.message
                .contains("variable `x`: 2 values for dimensions [3, 1]"),
            "{err}"
        );
    }

    /// A cell holding a cell holding a cell ... one level deeper than [`MAX_DEPTH`]: an error, not a stack
    /// overflow; one level less reads.
    #[test]
    fn cells_nested_too_deep_are_an_error() {
        let nested = |levels: usize| {
            let mut inner = double_matrix("", 1, 1, &[7.0])[8..].to_vec();
            for _ in 0..levels {
                let mut body = element(6, &[1, 0, 0, 0, 0, 0, 0, 0]);
                body.extend(element(
                    5,
                    &[1i32.to_le_bytes(), 1i32.to_le_bytes()].concat(),
                ));
                body.extend(element(1, b""));
                body.extend(element(MI_MATRIX, &inner));
                inner = body;
            }
            let mut file = header();
            file.extend(element(MI_MATRIX, &inner));
            parse(&file, "t.mat")
        };
        assert!(nested(MAX_DEPTH).is_ok());
        let err = nested(MAX_DEPTH + 1).unwrap_err();
        assert!(err.message.contains("cells nested deeper than 8"), "{err}");
    }

    #[test]
    fn a_big_endian_or_headerless_file_is_refused() {
        let mut file = header();
        file[126] = b'M';
        file[127] = b'I';
        assert!(
            parse(&file, "t.mat")
                .unwrap_err()
                .message
                .contains("big-endian")
        );
        assert!(
            parse(b"hello", "t.mat")
                .unwrap_err()
                .message
                .contains("shorter than the 128-byte header")
        );
    }
}
