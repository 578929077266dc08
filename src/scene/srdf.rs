//! The part of a MoveIt SRDF the scene uses: `<disable_collisions link1=".." link2=".." reason=".."/>`.
//! The text is held to [`SRDF_LIMITS`] (size, nodes, depth, no DTD entities) before it is parsed.

use std::path::Path;

use crate::input_file::{read_bounded_text, InputFileError};

use super::xml_limits::{LineCursor, XmlLimitError, SRDF_LIMITS};
use crate::limits::{clip_text, shown_name};

/// One `<disable_collisions>` entry.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DisabledPair {
    pub link1: String,
    pub link2: String,
    /// `reason` attribute (`Adjacent`, `Never`, `Default`, ...), empty when absent.
    pub reason: String,
    /// Line in the SRDF.
    pub line: u32,
}

/// Why an SRDF could not be read.
#[derive(Debug, thiserror::Error)]
pub enum SrdfError {
    #[error("cannot read {source}")]
    Read { source: InputFileError },
    /// Beyond [`SRDF_LIMITS`]: refused before it is parsed.
    #[error("{origin}: refused: {source}")]
    Limit { origin: String, source: XmlLimitError },
    #[error("{origin}:{line}:{column}: malformed XML: {message}")]
    Xml { origin: String, line: u32, column: u32, message: String },
    #[error("{origin}:{line}: <disable_collisions> needs both link1 and link2")]
    Entry { origin: String, line: u32 },
    #[error("{origin}: the root element is <{}>, expected <robot>", shown_name(root))]
    Root { origin: String, root: String },
}

/// The disabled pairs of an SRDF file.
pub fn read_srdf_file(path: &Path) -> Result<Vec<DisabledPair>, SrdfError> {
    let text = read_bounded_text(path, SRDF_LIMITS.max_bytes, "SRDF").map_err(|source| SrdfError::Read { source })?;
    parse_srdf(&text, &path.display().to_string())
}

/// The disabled pairs of SRDF text (`origin` names it in messages).
pub fn parse_srdf(text: &str, origin: &str) -> Result<Vec<DisabledPair>, SrdfError> {
    let parsed = SRDF_LIMITS.parse(text).map_err(|source| SrdfError::Limit { origin: origin.to_string(), source })?;
    let doc = parsed.map_err(|e| SrdfError::Xml {
        origin: origin.to_string(),
        line: e.pos().row,
        column: e.pos().col,
        message: clip_text(&e.to_string(), 300),
    })?;
    let root = doc.root_element();
    if root.tag_name().name() != "robot" {
        return Err(SrdfError::Root { origin: origin.to_string(), root: root.tag_name().name().to_string() });
    }
    let mut out = Vec::new();
    let mut lines = LineCursor::new(text);
    for node in root.children().filter(|n| n.has_tag_name("disable_collisions")) {
        let line = lines.line_of(node.range().start);
        match (node.attribute("link1"), node.attribute("link2")) {
            (Some(a), Some(b)) => out.push(DisabledPair {
                link1: a.to_string(),
                link2: b.to_string(),
                reason: node.attribute("reason").unwrap_or("").to_string(),
                line,
            }),
            _ => return Err(SrdfError::Entry { origin: origin.to_string(), line }),
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_entries_with_lines() {
        let s = "<robot name=\"r\">\n<disable_collisions link1=\"a\" link2=\"b\" reason=\"Adjacent\"/>\n<group name=\"g\"/>\n<disable_collisions link1=\"b\" link2=\"c\"/>\n</robot>";
        let d = parse_srdf(s, "t.srdf").unwrap();
        assert_eq!(d.len(), 2);
        assert_eq!(
            (d[0].link1.as_str(), d[0].link2.as_str(), d[0].reason.as_str(), d[0].line),
            ("a", "b", "Adjacent", 2)
        );
        assert_eq!(d[1].line, 4);
        let e = parse_srdf("<robot><disable_collisions link1=\"a\"/></robot>", "t.srdf").unwrap_err();
        assert!(e.to_string().contains("t.srdf:1"), "{e}");
        let e = parse_srdf("<robot>", "t.srdf").unwrap_err();
        assert!(matches!(e, SrdfError::Xml { .. }), "{e}");
    }
}
