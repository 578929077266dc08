//! The part of a MoveIt SRDF the scene uses: `<disable_collisions link1=".." link2=".." reason=".."/>`.

use std::path::{Path, PathBuf};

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
    #[error("cannot read SRDF file {path}: {source}")]
    Read { path: PathBuf, source: std::io::Error },
    #[error("{origin}:{line}:{column}: malformed XML: {message}")]
    Xml { origin: String, line: u32, column: u32, message: String },
    #[error("{origin}:{line}: <disable_collisions> needs both link1 and link2")]
    Entry { origin: String, line: u32 },
    #[error("{origin}: the root element is <{root}>, expected <robot>")]
    Root { origin: String, root: String },
}

/// The disabled pairs of an SRDF file.
pub fn read_srdf_file(path: &Path) -> Result<Vec<DisabledPair>, SrdfError> {
    let text = std::fs::read_to_string(path).map_err(|source| SrdfError::Read { path: path.to_path_buf(), source })?;
    parse_srdf(&text, &path.display().to_string())
}

/// The disabled pairs of SRDF text (`origin` names it in messages).
pub fn parse_srdf(text: &str, origin: &str) -> Result<Vec<DisabledPair>, SrdfError> {
    let opts = roxmltree::ParsingOptions { allow_dtd: true, ..Default::default() };
    let doc = roxmltree::Document::parse_with_options(text, opts).map_err(|e| SrdfError::Xml {
        origin: origin.to_string(),
        line: e.pos().row,
        column: e.pos().col,
        message: e.to_string(),
    })?;
    let root = doc.root_element();
    if root.tag_name().name() != "robot" {
        return Err(SrdfError::Root { origin: origin.to_string(), root: root.tag_name().name().to_string() });
    }
    let mut out = Vec::new();
    for node in root.children().filter(|n| n.has_tag_name("disable_collisions")) {
        let line = doc.text_pos_at(node.range().start).row;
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
        assert_eq!((d[0].link1.as_str(), d[0].link2.as_str(), d[0].reason.as_str(), d[0].line), ("a", "b", "Adjacent", 2));
        assert_eq!(d[1].line, 4);
        let e = parse_srdf("<robot><disable_collisions link1=\"a\"/></robot>", "t.srdf").unwrap_err();
        assert!(e.to_string().contains("t.srdf:1"), "{e}");
        let e = parse_srdf("<robot>", "t.srdf").unwrap_err();
        assert!(matches!(e, SrdfError::Xml { .. }), "{e}");
    }
}
