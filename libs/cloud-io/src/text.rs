//! Byte-level helpers shared by the text parts of the formats: line splitting with line
//! numbers, whitespace tokens, number parsing without allocating, exact float printing.

use std::io::Write;

/// Separators inside a line. `\r` is here so CRLF files parse like LF ones.
pub(crate) fn is_space(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\r' | b'\x0b' | b'\x0c')
}

/// Lines of `data` starting at byte `pos`, each with its 1-based line number (`first_line`
/// for the first) and the offset just past its `\n` (or the end of the data).
pub(crate) struct Lines<'a> {
    data: &'a [u8],
    pos: usize,
    line: usize,
}

impl<'a> Lines<'a> {
    pub(crate) fn new(data: &'a [u8], pos: usize, first_line: usize) -> Self {
        Self {
            data,
            pos,
            line: first_line,
        }
    }
}

impl<'a> Iterator for Lines<'a> {
    /// `(line number, line without its '\n', offset after the line)`.
    type Item = (usize, &'a [u8], usize);

    fn next(&mut self) -> Option<Self::Item> {
        if self.pos >= self.data.len() {
            return None;
        }
        let rest = &self.data[self.pos..];
        let (line, advance) = match rest.iter().position(|&b| b == b'\n') {
            Some(i) => (&rest[..i], i + 1),
            None => (rest, rest.len()),
        };
        self.pos += advance;
        let number = self.line;
        self.line += 1;
        Some((number, line, self.pos))
    }
}

/// Whitespace-separated tokens of one line.
pub(crate) fn tokens(line: &[u8]) -> impl Iterator<Item = &[u8]> {
    line.split(|&b| is_space(b)).filter(|t| !t.is_empty())
}

/// Whitespace-separated tokens across lines, with the line each token is on (PLY ascii
/// bodies, where a row's values are only conventionally on one line).
pub(crate) struct TokenStream<'a> {
    data: &'a [u8],
    pos: usize,
    line: usize,
}

impl<'a> TokenStream<'a> {
    pub(crate) fn new(data: &'a [u8], pos: usize, first_line: usize) -> Self {
        Self {
            data,
            pos,
            line: first_line,
        }
    }

    /// Line of the next token (or of the end of the data).
    pub(crate) fn line(&mut self) -> usize {
        self.skip_space();
        self.line
    }

    fn skip_space(&mut self) {
        while let Some(&b) = self.data.get(self.pos) {
            if b == b'\n' {
                self.line += 1;
            } else if !is_space(b) {
                break;
            }
            self.pos += 1;
        }
    }

    pub(crate) fn next_token(&mut self) -> Option<&'a [u8]> {
        self.skip_space();
        let start = self.pos;
        while let Some(&b) = self.data.get(self.pos) {
            if b == b'\n' || is_space(b) {
                break;
            }
            self.pos += 1;
        }
        (self.pos > start).then(|| &self.data[start..self.pos])
    }

    /// Bytes left after the current position (a bound on how many tokens can follow).
    pub(crate) fn remaining(&self) -> usize {
        self.data.len() - self.pos
    }
}

/// Parses a decimal float; `nan`, `NaN`, `-nan` and friends become the canonical quiet NaN
/// (`f32::NAN`), so every text NaN reads back as the same bits.
pub(crate) fn parse_f32(token: &[u8]) -> Option<f32> {
    let v: f32 = std::str::from_utf8(token).ok()?.parse().ok()?;
    Some(if v.is_nan() { f32::NAN } else { v })
}

pub(crate) fn parse_f64(token: &[u8]) -> Option<f64> {
    let v: f64 = std::str::from_utf8(token).ok()?.parse().ok()?;
    Some(if v.is_nan() { f64::NAN } else { v })
}

/// Parses a decimal integer (optional sign) into any integer type, range-checked.
pub(crate) fn parse_int<T: std::str::FromStr>(token: &[u8]) -> Option<T> {
    std::str::from_utf8(token).ok()?.parse().ok()
}

/// A token or line quoted for an error message: lossy UTF-8, cut at 40 characters so a
/// binary blob mistaken for text does not flood the message.
pub(crate) fn show(bytes: &[u8]) -> String {
    let text = String::from_utf8_lossy(bytes);
    let mut shown: String = text.chars().take(40).collect();
    if text.chars().nth(40).is_some() {
        shown.push('…');
    }
    format!("{shown:?}")
}

/// Writes `v` so that parsing it gives back the same `f32` exactly: Rust's shortest
/// round-trip digits, in exponent form for very small or large magnitudes (plain `{}`
/// would print 1e-30 with 30 zeros). NaN is written `nan` (PCL's spelling), infinities
/// `inf` / `-inf`.
pub(crate) fn write_f32(out: &mut Vec<u8>, v: f32) {
    // Writing into a Vec cannot fail.
    let _ = if v.is_nan() {
        out.write_all(b"nan")
    } else if v != 0.0 && v.is_finite() && !(1e-4..1e15).contains(&v.abs()) {
        write!(out, "{v:e}")
    } else {
        write!(out, "{v}")
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_number_and_offsets() {
        let data = b"a\r\nbb\n\nc";
        let lines: Vec<_> = Lines::new(data, 0, 1).collect();
        assert_eq!(
            lines,
            vec![
                (1, &b"a\r"[..], 3),
                (2, &b"bb"[..], 6),
                (3, &b""[..], 7),
                (4, &b"c"[..], 8)
            ]
        );
        let toks: Vec<_> = tokens(b" 1\t2  3\r").collect();
        assert_eq!(toks, vec![&b"1"[..], b"2", b"3"]);
    }

    #[test]
    fn token_stream_tracks_lines() {
        let mut ts = TokenStream::new(b"1 2\n\n 3\n", 0, 10);
        assert_eq!(ts.next_token(), Some(&b"1"[..]));
        assert_eq!(ts.next_token(), Some(&b"2"[..]));
        assert_eq!(ts.line(), 12);
        assert_eq!(ts.next_token(), Some(&b"3"[..]));
        assert_eq!(ts.next_token(), None);
    }

    #[test]
    fn nan_spellings_are_canonical() {
        for s in ["nan", "NaN", "-nan", "NAN", "+nan"] {
            assert_eq!(
                parse_f32(s.as_bytes()).unwrap().to_bits(),
                f32::NAN.to_bits(),
                "{s}"
            );
        }
        assert_eq!(parse_f32(b"1e-5"), Some(1e-5));
        assert_eq!(parse_f32(b"abc"), None);
        assert_eq!(parse_f32(b"\xff"), None);
        assert_eq!(parse_int::<u8>(b"256"), None);
        assert_eq!(parse_int::<i16>(b"-3"), Some(-3));
    }

    #[test]
    fn floats_print_exactly() {
        let samples = [
            0.0f32,
            -0.0,
            0.1,
            1.0 / 3.0,
            1e-30,
            3.4e38,
            f32::MIN_POSITIVE,
            1e-45,
            123456.79,
            -2.5e15,
            f32::INFINITY,
        ];
        for v in samples {
            let mut out = Vec::new();
            write_f32(&mut out, v);
            assert!(out.len() < 20, "{}", String::from_utf8_lossy(&out));
            assert_eq!(parse_f32(&out).unwrap().to_bits(), v.to_bits(), "{v}");
        }
        let mut out = Vec::new();
        write_f32(&mut out, f32::NAN);
        assert_eq!(out, b"nan");
    }
}
