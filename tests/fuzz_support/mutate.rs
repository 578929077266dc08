//! The mutation engine: deterministic (every choice comes from the case's ChaCha8 generator), on
//! bytes (bit flips, interesting integers and floats over length fields, insertions, deletions,
//! duplications, splices, truncation) and on text tokens (numbers replaced by huge, NaN,
//! negative or tiny ones; strings by paths that escape, huge names; lines duplicated, repeated
//! thousands of times, deleted, spliced from another seed; deep nesting inserted).

use rand::{Rng, RngCore};
use rand_chacha::ChaCha8Rng;

/// Numbers a parser or a geometry routine may not expect.
pub const NUMBERS: &[&str] = &[
    "nan",
    "NaN",
    "-nan",
    "inf",
    "-inf",
    "Infinity",
    ".nan",
    ".inf",
    "1e308",
    "-1e308",
    "1.7976931348623157e308",
    "1e300",
    "1e154",
    "1e14",
    "1e7",
    "-1",
    "-1e-3",
    "0",
    "-0",
    "1e-9",
    "1e-12",
    "1e-300",
    "4.9e-324",
    "1e-320",
    "2147483648",
    "4294967296",
    "-2147483649",
    "18446744073709551616",
    "9999999999999999999999",
    "0x10",
    "1_000",
    "",
    "1e",
    "--1",
];

/// Strings that name things outside, nothing, or too much.
pub const STRINGS: &[&str] = &[
    "",
    " ",
    "..",
    "../..",
    "/",
    "package://",
    "package://../outside/x.stl",
    "package://demo_arm/../../x.stl",
    "package://demo_arm//etc/passwd",
    "file:///proc/self/status",
    "/dev/zero",
    "\u{0}",
    "\u{feff}",
    "é",
    "a/b",
    "*",
    "%s%n",
];

/// Interesting 32-bit values, written over length and count fields.
const U32S: &[u32] = &[
    0,
    1,
    2,
    3,
    4,
    7,
    8,
    0x7f,
    0x80,
    0xff,
    0x100,
    0xffff,
    0x1_0000,
    0x7fff_ffff,
    0x8000_0000,
    0xffff_fffe,
    0xffff_ffff,
];

const F64S: &[f64] =
    &[f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e308, -1e308, 1e-310, -0.0, 1e14, -1.0, f64::MAX, f64::MIN_POSITIVE];

/// Largest mutant (bytes): repetitions are cut to stay below it, so that generating a case
/// never costs more memory than the cases themselves may use.
pub const MAX_CASE_BYTES: usize = 8 << 20;

/// How many times `unit` bytes may be repeated within [`MAX_CASE_BYTES`].
fn max_times(unit: usize, wanted: usize) -> usize {
    wanted.min(MAX_CASE_BYTES / unit.max(1)).max(1)
}

/// How a target's text nests (for the deep-nesting mutation).
#[derive(Clone, Copy)]
pub struct Nesting {
    pub open: &'static str,
    pub close: &'static str,
}

/// Depths tried when nesting; the large ones are what a hostile peer sends.
const DEPTHS: &[usize] = &[2, 10, 100, 1_000, 5_000, 20_000, 100_000];

fn pick<'a, T>(rng: &mut ChaCha8Rng, v: &'a [T]) -> &'a T {
    &v[rng.random_range(0..v.len())]
}

fn pos(rng: &mut ChaCha8Rng, len: usize) -> usize {
    if len == 0 {
        0
    } else {
        rng.random_range(0..=len)
    }
}

/// A range inside `len`, short more often than long.
fn span(rng: &mut ChaCha8Rng, len: usize) -> (usize, usize) {
    if len == 0 {
        return (0, 0);
    }
    let a = rng.random_range(0..len);
    let max = (len - a).min(if rng.random_bool(0.8) { 16 } else { len });
    let n = rng.random_range(1..=max.max(1));
    (a, (a + n).min(len))
}

/// 1 to 4 byte-level mutations of `input` (`others`: seeds to splice from).
pub fn mutate_bytes(rng: &mut ChaCha8Rng, input: &[u8], others: &[Vec<u8>]) -> Vec<u8> {
    let mut b = input.to_vec();
    for _ in 0..rng.random_range(1..=4) {
        byte_op(rng, &mut b, others);
        b.truncate(MAX_CASE_BYTES);
    }
    b
}

fn byte_op(rng: &mut ChaCha8Rng, b: &mut Vec<u8>, others: &[Vec<u8>]) {
    let len = b.len();
    match rng.random_range(0..11) {
        0 if len > 0 => {
            let i = rng.random_range(0..len);
            b[i] ^= 1 << rng.random_range(0..8);
        }
        1 if len > 0 => {
            let i = rng.random_range(0..len);
            b[i] = *pick(rng, &[0u8, 1, 0x7f, 0x80, 0xff, b'<', b'{', b'[', b'"', b'\n']);
        }
        2 if len >= 4 => {
            // Interesting u32 over a (likely) length field: aligned offsets first.
            let i = if rng.random_bool(0.7) { rng.random_range(0..len / 4) * 4 } else { rng.random_range(0..=len - 4) };
            let v = if rng.random_bool(0.2) { len as u32 } else { *pick(rng, U32S) };
            let bytes = if rng.random_bool(0.8) { v.to_le_bytes() } else { v.to_be_bytes() };
            b[i..i + 4].copy_from_slice(&bytes);
        }
        3 if len >= 8 => {
            // CDR aligns doubles to 8 bytes after the 4-byte encapsulation header.
            let i = rng.random_range(0..len / 8) * 8 + if rng.random_bool(0.5) { 4 } else { 0 };
            let i = i.min(len - 8);
            b[i..i + 8].copy_from_slice(&pick(rng, F64S).to_le_bytes());
        }
        4 => {
            let at = pos(rng, len);
            let n = rng.random_range(1..=32);
            let ins: Vec<u8> = (0..n).map(|_| rng.random()).collect();
            b.splice(at..at, ins);
        }
        5 if len > 0 => {
            let (a, e) = span(rng, len);
            b.drain(a..e);
        }
        6 if len > 0 => {
            // Duplicate a chunk (repeated records, repeated elements).
            let (a, e) = span(rng, len);
            let chunk = b[a..e].to_vec();
            let at = pos(rng, b.len());
            let times = max_times(chunk.len(), *pick(rng, &[1usize, 2, 16, 256]));
            let rep: Vec<u8> = chunk.iter().copied().cycle().take(chunk.len() * times).collect();
            b.splice(at..at, rep);
        }
        7 if !others.is_empty() => {
            // Splice: a prefix of this input, a suffix of another seed.
            let o = pick(rng, others);
            let cut = pos(rng, len);
            let from = pos(rng, o.len());
            b.truncate(cut);
            b.extend_from_slice(&o[from..]);
        }
        8 if len > 0 => {
            let cut = rng.random_range(0..len);
            b.truncate(cut);
        }
        9 if len > 0 => {
            // Overwrite a chunk with random bytes.
            let (a, e) = span(rng, len);
            rng.fill_bytes(&mut b[a..e]);
        }
        _ => {
            let at = pos(rng, len);
            let n = rng.random_range(1..=8);
            b.splice(at..at, std::iter::repeat_n(0u8, n));
        }
    }
}

/// Token classes of a text.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Kind {
    Number,
    Word,
    Other,
}

/// Splits `s` into tokens (numbers, words, single other characters), keeping every byte.
fn tokens(s: &str) -> Vec<(Kind, std::ops::Range<usize>)> {
    let bytes = s.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        let start = i;
        let kind = if c.is_ascii_digit()
            || ((c == b'-' || c == b'.') && bytes.get(i + 1).is_some_and(|d| d.is_ascii_digit()))
        {
            i += 1;
            while i < bytes.len() && (bytes[i].is_ascii_digit() || matches!(bytes[i], b'.' | b'e' | b'E' | b'+' | b'-'))
            {
                i += 1;
            }
            Kind::Number
        } else if c.is_ascii_alphabetic() || c == b'_' {
            while i < bytes.len() && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_') {
                i += 1;
            }
            Kind::Word
        } else {
            i += 1;
            while i < bytes.len() && !s.is_char_boundary(i) {
                i += 1;
            }
            Kind::Other
        };
        out.push((kind, start..i));
    }
    out
}

/// 1 to 3 token-level mutations of a text (or, one time in eight, byte-level ones).
pub fn mutate_text(rng: &mut ChaCha8Rng, input: &[u8], others: &[Vec<u8>], nesting: &[Nesting]) -> Vec<u8> {
    if rng.random_range(0..8) == 0 {
        return mutate_bytes(rng, input, others);
    }
    let mut text = String::from_utf8_lossy(input).into_owned();
    for _ in 0..rng.random_range(1..=3) {
        text = text_op(rng, &text, others, nesting);
        if text.len() > MAX_CASE_BYTES {
            let mut cut = MAX_CASE_BYTES;
            while !text.is_char_boundary(cut) {
                cut -= 1;
            }
            text.truncate(cut);
        }
    }
    text.into_bytes()
}

fn line_starts(s: &str) -> Vec<usize> {
    let mut v = vec![0];
    v.extend(s.match_indices('\n').map(|(i, _)| i + 1));
    v
}

/// A random whole line of `s` as a byte range (with its newline).
fn line_span(rng: &mut ChaCha8Rng, s: &str) -> std::ops::Range<usize> {
    let starts = line_starts(s);
    let k = rng.random_range(0..starts.len());
    let end = starts.get(k + 1).copied().unwrap_or(s.len());
    starts[k]..end
}

fn replace_token(rng: &mut ChaCha8Rng, s: &str, kind: Kind, with: &str) -> String {
    let toks: Vec<_> = tokens(s).into_iter().filter(|(k, _)| *k == kind).collect();
    if toks.is_empty() {
        return s.to_string();
    }
    let (_, r) = pick(rng, &toks).clone();
    format!("{}{}{}", &s[..r.start], with, &s[r.end..])
}

fn text_op(rng: &mut ChaCha8Rng, s: &str, others: &[Vec<u8>], nesting: &[Nesting]) -> String {
    match rng.random_range(0..10) {
        0..=2 => {
            let n = *pick(rng, NUMBERS);
            replace_token(rng, s, Kind::Number, n)
        }
        3 => {
            let w = if rng.random_bool(0.15) {
                // A huge name: 64 kB to 1 MB.
                "n".repeat(*pick(rng, &[65_536usize, 1 << 20]))
            } else {
                pick(rng, STRINGS).to_string()
            };
            replace_token(rng, s, Kind::Word, &w)
        }
        4 => {
            // Repeat a line: a few times, or thousands (expansion).
            let r = line_span(rng, s);
            let line = s[r.clone()].to_string();
            let times = max_times(line.len() + 1, *pick(rng, &[1usize, 2, 10, 1_000, 20_000]));
            let mut line = line;
            if !line.ends_with('\n') {
                line.push('\n');
            }
            format!("{}{}{}", &s[..r.start], line.repeat(times + 1), &s[r.end..])
        }
        5 => {
            let r = line_span(rng, s);
            format!("{}{}", &s[..r.start], &s[r.end..])
        }
        6 if !nesting.is_empty() => {
            let n = *pick(rng, nesting);
            let depth = *pick(rng, DEPTHS);
            let starts = line_starts(s);
            let at = *pick(rng, &starts);
            format!("{}{}{}{}", &s[..at], n.open.repeat(depth), n.close.repeat(depth), &s[at..])
        }
        7 if !others.is_empty() => {
            // Splice lines of another seed in.
            let o = String::from_utf8_lossy(&others[rng.random_range(0..others.len())]).into_owned();
            let r = line_span(rng, &o);
            let starts = line_starts(s);
            let at = *pick(rng, &starts);
            format!("{}{}{}", &s[..at], &o[r], &s[at..])
        }
        8 => {
            // Truncate at a char boundary.
            let mut cut = pos(rng, s.len());
            while !s.is_char_boundary(cut) {
                cut -= 1;
            }
            s[..cut].to_string()
        }
        _ => {
            // Swap two lines.
            let a = line_span(rng, s);
            let b = line_span(rng, s);
            if a.end <= b.start {
                format!("{}{}{}{}{}", &s[..a.start], &s[b.clone()], &s[a.end..b.start], &s[a.clone()], &s[b.end..])
            } else {
                s.to_string()
            }
        }
    }
}
