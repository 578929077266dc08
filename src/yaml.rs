//! YAML read event by event with libyaml, with a bound on the nesting.
//!
//! Two users: `--params-file` (a node tree typed as rcl types it, [`parse_documents`]) and the
//! pairs config, whose nesting is checked ([`check_nesting`]) before serde_norway reads it.
//!
//! Parameter files are read as rcl_yaml_param_parser reads them: libyaml events (the same parser rcl uses, here its
//! Rust translation `unsafe-libyaml-norway`, already serde_norway's back end) and rcl's scalar
//! typing (`parse.c`, `get_value`).
//!
//! Why not serde_norway's `Value`: rcl types a scalar from its text *and its style*: plain `yes`
//! is a bool but `"yes"` a string, plain `010` is the octal integer 8, plain `inf` a double,
//! plain `null` the string "null". serde's data model forgets the style, so both rcl's YAML 1.1
//! words and its C `strtoll`/`strtod` rules would be lost.

use std::ffi::CStr;
use std::mem::MaybeUninit;

use unsafe_libyaml_norway as unsafe_sys;

/// Deepest nesting accepted (serde_norway's own limit is 128); deeper input is an error, not a
/// stack overflow.
const MAX_DEPTH: usize = 128;

/// A scalar with what rcl's typing needs.
#[derive(Clone, Debug)]
pub(crate) struct Scalar {
    pub value: String,
    /// Not single- or double-quoted: rcl types such scalars (plain and block `|`/`>` ones).
    pub typed: bool,
    /// Explicit `!!str` tag.
    pub str_tag: bool,
    /// 1-based line.
    pub line: usize,
}

/// A YAML node tree built from libyaml events.
#[derive(Clone, Debug)]
pub(crate) enum Node {
    Scalar(Scalar),
    Sequence { items: Vec<Node>, line: usize },
    Mapping { entries: Vec<(Node, Node)>, line: usize },
}

impl Node {
    pub fn line(&self) -> usize {
        match self {
            Node::Scalar(s) => s.line,
            Node::Sequence { line, .. } | Node::Mapping { line, .. } => *line,
        }
    }
}

/// A YAML problem: the message and the 1-based line it was found at (0 if unknown).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct YamlError {
    pub line: usize,
    pub message: String,
}

fn err<T>(line: usize, message: impl Into<String>) -> Result<T, YamlError> {
    Err(YamlError { line, message: message.into() })
}

/// Checks that no collection in `text` is nested deeper than `max_depth`, reading events only as
/// far as needed.
///
/// Why before serde_norway: libyaml's scanner keeps one pending simple key per flow level and
/// revisits all of them at every token, so reading `{a: {a: ...}}` takes time in the square of
/// the depth (64 000 levels, 256 kB: 25 s), and serde_norway reads every event before its own
/// depth limit applies. Here reading stops at the first level too deep. A syntax error is left
/// for the caller's parser to describe: up to it, the nesting was within bounds.
pub(crate) fn check_nesting(text: &str, max_depth: usize) -> Result<(), YamlError> {
    let mut parser = EventParser::new(text);
    let mut depth = 0usize;
    loop {
        let Ok(ev) = parser.next_event() else { return Ok(()) };
        match ev.kind {
            EventKind::StreamEnd => return Ok(()),
            EventKind::SequenceStart | EventKind::MappingStart => {
                depth += 1;
                if depth > max_depth {
                    return err(ev.line, format!("nesting deeper than {max_depth} levels"));
                }
            }
            EventKind::SequenceEnd | EventKind::MappingEnd => depth = depth.saturating_sub(1),
            _ => {}
        }
    }
}

/// Parses `text` into its documents (a stream may hold several; rcl reads them in order).
pub(crate) fn parse_documents(text: &str) -> Result<Vec<Node>, YamlError> {
    let mut parser = EventParser::new(text);
    let mut docs = Vec::new();
    loop {
        let ev = parser.next()?;
        match ev.kind {
            EventKind::StreamStart | EventKind::DocumentEnd => {}
            EventKind::StreamEnd => return Ok(docs),
            EventKind::DocumentStart => docs.push(build(&mut parser, 0)?),
            other => return err(ev.line, format!("unexpected YAML event {other:?}")),
        }
    }
}

/// Reads the next node (document content, sequence item, mapping key or value).
fn build(parser: &mut EventParser, depth: usize) -> Result<Node, YamlError> {
    let ev = parser.next()?;
    if depth > MAX_DEPTH {
        return err(ev.line, format!("nesting deeper than {MAX_DEPTH} levels"));
    }
    match ev.kind {
        EventKind::Scalar(s) => Ok(Node::Scalar(s)),
        EventKind::Alias => err(ev.line, "aliases (*name) are not supported, as in rcl"),
        EventKind::SequenceStart => {
            let mut items = Vec::new();
            while !parser.peek_end(EventKind::is_sequence_end)? {
                items.push(build(parser, depth + 1)?);
            }
            Ok(Node::Sequence { items, line: ev.line })
        }
        EventKind::MappingStart => {
            let mut entries = Vec::new();
            while !parser.peek_end(EventKind::is_mapping_end)? {
                let key = build(parser, depth + 1)?;
                let value = build(parser, depth + 1)?;
                entries.push((key, value));
            }
            Ok(Node::Mapping { entries, line: ev.line })
        }
        other => err(ev.line, format!("unexpected YAML event {other:?}")),
    }
}

/// The type rcl gives a scalar.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Typed {
    Bool(bool),
    Integer(i64),
    Double(f64),
    String(String),
}

impl Typed {
    pub fn type_name(&self) -> &'static str {
        match self {
            Typed::Bool(_) => "bool",
            Typed::Integer(_) => "integer",
            Typed::Double(_) => "double",
            Typed::String(_) => "string",
        }
    }
}

/// rcl's `get_value`: `!!str` and quoted scalars are strings; otherwise YAML 1.1 booleans, then a
/// whole-string C `strtoll(.., 0)` integer (so `0x1F` and octal `010` too), then a whole-string
/// `strtod` double (plus YAML's `.inf`/`.nan`), else a string.
pub(crate) fn type_scalar(s: &Scalar) -> Typed {
    if s.str_tag || !s.typed {
        return Typed::String(s.value.clone());
    }
    let v = s.value.as_str();
    const TRUE: [&str; 11] = ["Y", "y", "yes", "Yes", "YES", "true", "True", "TRUE", "on", "On", "ON"];
    const FALSE: [&str; 11] = ["N", "n", "no", "No", "NO", "false", "False", "FALSE", "off", "Off", "OFF"];
    if TRUE.contains(&v) {
        return Typed::Bool(true);
    }
    if FALSE.contains(&v) {
        return Typed::Bool(false);
    }
    if let Some(i) = c_strtoll_whole(v) {
        return Typed::Integer(i);
    }
    const SPECIAL: [&str; 12] =
        [".nan", ".NaN", ".NAN", ".inf", ".Inf", ".INF", "+.inf", "+.Inf", "+.INF", "-.inf", "-.Inf", "-.INF"];
    if SPECIAL.contains(&v) {
        let magnitude = if v.to_ascii_lowercase().ends_with("nan") { f64::NAN } else { f64::INFINITY };
        return Typed::Double(if v.starts_with('-') { -magnitude } else { magnitude });
    }
    if let Some(d) = c_strtod_whole(v) {
        return Typed::Double(d);
    }
    Typed::String(s.value.clone())
}

fn skip_c_space(s: &str) -> &str {
    s.trim_start_matches([' ', '\t', '\n', '\x0b', '\x0c', '\r'])
}

fn split_sign(s: &str) -> (bool, &str) {
    match s.as_bytes().first() {
        Some(b'-') => (true, &s[1..]),
        Some(b'+') => (false, &s[1..]),
        _ => (false, s),
    }
}

/// `strtoll(s, &end, 0)` that must consume all of `s` without `ERANGE`.
fn c_strtoll_whole(s: &str) -> Option<i64> {
    let (negative, body) = split_sign(skip_c_space(s));
    let (radix, digits) = if let Some(hex) = body.strip_prefix("0x").or_else(|| body.strip_prefix("0X")) {
        (16, hex)
    } else if body.len() > 1 && body.starts_with('0') {
        (8, &body[1..])
    } else {
        (10, body)
    };
    if digits.is_empty() || !digits.chars().all(|c| c.is_digit(radix)) {
        return None;
    }
    let magnitude = u128::from_str_radix(digits, radix).ok()?;
    if negative {
        if magnitude > i64::MAX as u128 + 1 {
            return None;
        }
        Some((magnitude as i128).wrapping_neg() as i64)
    } else {
        i64::try_from(magnitude).ok()
    }
}

/// `strtod(s, &end)` that must consume all of `s` without `ERANGE` (overflow, or underflow to
/// zero or a subnormal, as glibc reports it).
fn c_strtod_whole(s: &str) -> Option<f64> {
    let (negative, body) = split_sign(skip_c_space(s));
    let lower = body.to_ascii_lowercase();
    let magnitude = if lower == "inf" || lower == "infinity" {
        return Some(if negative { f64::NEG_INFINITY } else { f64::INFINITY });
    } else if lower == "nan"
        || (lower.starts_with("nan(")
            && lower.ends_with(')')
            && lower[4..lower.len() - 1].chars().all(|c| c.is_ascii_alphanumeric() || c == '_'))
    {
        return Some(if negative { -f64::NAN } else { f64::NAN });
    } else if let Some(hex) = lower.strip_prefix("0x") {
        hex_float(hex)?
    } else {
        decimal_float(body)?
    };
    // 'e' is a hex digit: only hex floats have their exponent after 'p'.
    let mantissa = match lower.strip_prefix("0x") {
        Some(hex) => hex.split('p').next(),
        None => lower.split('e').next(),
    }
    .unwrap_or("");
    let nonzero = mantissa.chars().any(|c| c.is_ascii_hexdigit() && c != '0');
    if magnitude.is_infinite() || (nonzero && magnitude < f64::MIN_POSITIVE) {
        return None;
    }
    Some(if negative { -magnitude } else { magnitude })
}

/// `digits [. digits] [e [+-] digits]` with at least one mantissa digit.
fn decimal_float(s: &str) -> Option<f64> {
    let b = s.as_bytes();
    let mut i = 0;
    let int_digits = b.iter().take_while(|c| c.is_ascii_digit()).count();
    i += int_digits;
    let mut frac_digits = 0;
    if b.get(i) == Some(&b'.') {
        i += 1;
        frac_digits = b[i..].iter().take_while(|c| c.is_ascii_digit()).count();
        i += frac_digits;
    }
    if int_digits + frac_digits == 0 {
        return None;
    }
    if matches!(b.get(i), Some(b'e' | b'E')) {
        let mut j = i + 1;
        if matches!(b.get(j), Some(b'+' | b'-')) {
            j += 1;
        }
        let exp_digits = b[j.min(b.len())..].iter().take_while(|c| c.is_ascii_digit()).count();
        if exp_digits == 0 {
            return None; // strtod would stop before the 'e': not a whole-string double
        }
        i = j + exp_digits;
    }
    if i != b.len() {
        return None;
    }
    s.parse::<f64>().ok()
}

/// C99 hexadecimal float mantissa after `0x`: `hex [. hex] [p [+-] digits]`.
fn hex_float(s: &str) -> Option<f64> {
    let (mantissa, exponent) = match s.find('p') {
        Some(p) => (&s[..p], Some(&s[p + 1..])),
        None => (s, None),
    };
    let (int_part, frac_part) = mantissa.split_once('.').unwrap_or((mantissa, ""));
    if int_part.len() + frac_part.len() == 0
        || !int_part.chars().chain(frac_part.chars()).all(|c| c.is_ascii_hexdigit())
    {
        return None;
    }
    let mut value = 0f64;
    for c in int_part.chars().chain(frac_part.chars()) {
        value = value * 16.0 + f64::from(c.to_digit(16)?);
    }
    let mut exp: i64 = -4 * frac_part.len() as i64;
    if let Some(e) = exponent {
        let (neg, digits) = split_sign(e);
        if digits.is_empty() || !digits.bytes().all(|c| c.is_ascii_digit()) {
            return None;
        }
        let e: i64 = digits.parse().unwrap_or(i64::MAX / 2);
        exp += if neg { -e } else { e };
    }
    Some(value * 2f64.powi(exp.clamp(-2000, 2000) as i32))
}

#[derive(Debug)]
enum EventKind {
    StreamStart,
    StreamEnd,
    DocumentStart,
    DocumentEnd,
    Alias,
    Scalar(Scalar),
    SequenceStart,
    SequenceEnd,
    MappingStart,
    MappingEnd,
}

impl EventKind {
    fn is_sequence_end(&self) -> bool {
        matches!(self, EventKind::SequenceEnd)
    }
    fn is_mapping_end(&self) -> bool {
        matches!(self, EventKind::MappingEnd)
    }
}

struct Event {
    kind: EventKind,
    line: usize,
}

/// Owns a libyaml parser reading `input`. The parser lives in a `Box` (libyaml keeps pointers
/// to its buffers and to the input, never to itself, but it is never moved either) and the input
/// in a `Vec` whose heap buffer does not move while the parser reads it.
struct EventParser {
    parser: Box<MaybeUninit<unsafe_sys::yaml_parser_t>>,
    _input: Vec<u8>,
    peeked: Option<Event>,
    /// Line of the last event read, for errors from libyaml (whose message fields are private).
    last_line: usize,
    /// The text, to ask serde_norway (the same libyaml) for a described syntax error.
    text: String,
    failed: bool,
}

impl EventParser {
    fn new(text: &str) -> EventParser {
        let input = text.as_bytes().to_vec();
        let mut parser = Box::new(MaybeUninit::<unsafe_sys::yaml_parser_t>::uninit());
        // SAFETY: `yaml_parser_initialize` fully initialises the struct it is given (it only
        // fails on allocation failure, which aborts in Rust's allocator first); the input
        // buffer outlives the parser (both are dropped together, parser first, in `Drop`).
        unsafe {
            let p = parser.as_mut_ptr();
            let ok = unsafe_sys::yaml_parser_initialize(p).ok;
            assert!(ok, "libyaml parser allocation failed");
            unsafe_sys::yaml_parser_set_encoding(p, unsafe_sys::YAML_UTF8_ENCODING);
            unsafe_sys::yaml_parser_set_input_string(p, input.as_ptr(), input.len() as u64);
        }
        EventParser { parser, _input: input, peeked: None, last_line: 1, text: text.to_owned(), failed: false }
    }

    fn syntax_error(&self) -> YamlError {
        // libyaml's own message is in private fields; serde_norway runs the same libyaml and
        // reports it with line and column.
        let message = match serde_norway::from_str::<serde_norway::Value>(&self.text) {
            Err(e) => format!("invalid YAML: {e}"),
            Ok(_) => "invalid YAML".to_owned(),
        };
        let line = serde_norway::from_str::<serde_norway::Value>(&self.text)
            .err()
            .and_then(|e| e.location().map(|l| l.line()))
            .unwrap_or(self.last_line);
        YamlError { line, message }
    }

    fn next(&mut self) -> Result<Event, YamlError> {
        if let Some(ev) = self.peeked.take() {
            return Ok(ev);
        }
        self.next_event().map_err(|()| self.syntax_error())
    }

    /// The next event from libyaml; `Err(())` on a syntax error, without describing it.
    fn next_event(&mut self) -> Result<Event, ()> {
        if self.failed {
            return Err(());
        }
        let mut event = MaybeUninit::<unsafe_sys::yaml_event_t>::uninit();
        // SAFETY: the parser was initialised in `new`; after a failure libyaml must not be
        // called again (guarded by `failed`). On success the event is initialised; it is read
        // while alive and released with `yaml_event_delete` exactly once.
        unsafe {
            if unsafe_sys::yaml_parser_parse(self.parser.as_mut_ptr(), event.as_mut_ptr()).fail {
                self.failed = true;
                return Err(());
            }
            let e = event.as_mut_ptr();
            let line = (*e).start_mark.line as usize + 1;
            let kind = match (*e).type_ {
                unsafe_sys::YAML_STREAM_START_EVENT => EventKind::StreamStart,
                unsafe_sys::YAML_STREAM_END_EVENT => EventKind::StreamEnd,
                unsafe_sys::YAML_DOCUMENT_START_EVENT => EventKind::DocumentStart,
                unsafe_sys::YAML_DOCUMENT_END_EVENT => EventKind::DocumentEnd,
                unsafe_sys::YAML_ALIAS_EVENT => EventKind::Alias,
                unsafe_sys::YAML_SEQUENCE_START_EVENT => EventKind::SequenceStart,
                unsafe_sys::YAML_SEQUENCE_END_EVENT => EventKind::SequenceEnd,
                unsafe_sys::YAML_MAPPING_START_EVENT => EventKind::MappingStart,
                unsafe_sys::YAML_MAPPING_END_EVENT => EventKind::MappingEnd,
                unsafe_sys::YAML_SCALAR_EVENT => {
                    let data = (*e).data.scalar;
                    let bytes = std::slice::from_raw_parts(data.value, data.length as usize);
                    let str_tag =
                        !data.tag.is_null() && CStr::from_ptr(data.tag.cast()).to_bytes() == b"tag:yaml.org,2002:str";
                    let typed = !matches!(
                        data.style,
                        unsafe_sys::YAML_SINGLE_QUOTED_SCALAR_STYLE | unsafe_sys::YAML_DOUBLE_QUOTED_SCALAR_STYLE
                    );
                    EventKind::Scalar(Scalar {
                        value: String::from_utf8_lossy(bytes).into_owned(),
                        typed,
                        str_tag,
                        line,
                    })
                }
                _ => EventKind::StreamEnd,
            };
            unsafe_sys::yaml_event_delete(e);
            self.last_line = line;
            Ok(Event { kind, line })
        }
    }

    /// Consumes the next event if `is_end` accepts it; otherwise keeps it for `next`.
    fn peek_end(&mut self, is_end: fn(&EventKind) -> bool) -> Result<bool, YamlError> {
        let ev = self.next()?;
        if is_end(&ev.kind) {
            return Ok(true);
        }
        if matches!(ev.kind, EventKind::StreamEnd) {
            return err(ev.line, "unexpected end of YAML");
        }
        self.peeked = Some(ev);
        Ok(false)
    }
}

impl Drop for EventParser {
    fn drop(&mut self) {
        // SAFETY: initialised in `new`, deleted once; the input buffer is dropped after this.
        unsafe { unsafe_sys::yaml_parser_delete(self.parser.as_mut_ptr()) }
    }
}
