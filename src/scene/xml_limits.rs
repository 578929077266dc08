//! Limits on the XML of a robot description (URDF) or an SRDF, checked before any XML parser
//! builds a tree of it.
//!
//! Why: a URDF can arrive from any DDS peer (`/robot_description`), and the parsers behind it
//! each have a weak spot. RustyXML (inside urdf-rs) recurses once per nesting level, so 20 000
//! nested elements overflow the stack and abort the process; a DTD entity of 100 kB used 10 000
//! times makes roxmltree expand a gigabyte of text; every element costs a few hundred bytes in
//! urdf-rs's tree. Bounding the bytes, the nodes and the depth bounds the time, the memory and the
//! stack of reading any description. Each limit is listed in `docs/reliability.md`.
//!
//! Entities: neither urdfdom (TinyXML2) nor urdf-rs expands DTD entities, so no URDF a ROS tool
//! can load uses them; a document that declares one is refused instead of expanded.

/// The bounds one kind of XML document is held to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct XmlLimits {
    /// Largest document, in bytes (of a file or of a `/robot_description` string).
    pub max_bytes: u64,
    /// Most XML nodes (elements, text runs, comments, processing instructions) in the document.
    pub max_nodes: u32,
    /// Deepest nesting of elements (the root element is at depth 1).
    pub max_depth: usize,
}

/// Limits of a URDF: 4 MiB, 100 000 nodes, 64 levels. The 107 URDFs and SRDFs of
/// example-robot-data (humanoids, quadrupeds, dual arms) are at most 211 kB, 3 851 elements and
/// 7 levels deep. At the limits reading takes about 1 s and 150 MB (urdf-rs keeps a tree of
/// every element with its attributes); it is the node count that bounds the memory.
pub const URDF_LIMITS: XmlLimits = XmlLimits { max_bytes: 4 * 1024 * 1024, max_nodes: 100_000, max_depth: 64 };

/// Limits of an SRDF: as a URDF (a MoveIt SRDF of a 200-link robot has ~20 000 entries).
pub const SRDF_LIMITS: XmlLimits = URDF_LIMITS;

/// A document beyond one of its [`XmlLimits`], or with an entity declaration.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum XmlLimitError {
    #[error("{bytes} bytes is more than the limit of {limit} bytes (docs/reliability.md)")]
    TooLarge { bytes: u64, limit: u64 },
    #[error(
        "line {line}: the DTD declares an entity (<!ENTITY ...>); robot description readers \
         (urdfdom, urdf-rs) do not expand entities, so they are refused rather than expanded \
         (docs/reliability.md)"
    )]
    EntityDeclaration { line: u32 },
    #[error("more than {limit} XML nodes (elements, text, comments) (docs/reliability.md)")]
    TooManyNodes { limit: u32 },
    #[error("line {line}: <{element}> is nested more than {limit} elements deep, the limit (docs/reliability.md)")]
    TooDeep { line: u32, element: String, limit: usize },
}

impl XmlLimits {
    /// The checks that must come before parsing: the size, and no entity declaration (whose
    /// expansion would happen inside the parser).
    pub fn check_text(&self, text: &str) -> Result<(), XmlLimitError> {
        let bytes = text.len() as u64;
        if bytes > self.max_bytes {
            return Err(XmlLimitError::TooLarge { bytes, limit: self.max_bytes });
        }
        // XML keywords are case-sensitive: `<!ENTITY` is the only spelling of a declaration.
        if let Some(at) = text.find("<!ENTITY") {
            return Err(XmlLimitError::EntityDeclaration { line: line_at(text, at) });
        }
        Ok(())
    }

    /// roxmltree options that stop the parse at [`Self::max_nodes`]. A DTD is allowed (some
    /// exporters write `<!DOCTYPE robot>`); [`Self::check_text`] has refused entity declarations.
    pub fn parsing_options<'a>(&self) -> roxmltree::ParsingOptions<'a> {
        roxmltree::ParsingOptions { allow_dtd: true, nodes_limit: self.max_nodes, ..Default::default() }
    }

    /// Parses `text` with roxmltree within these limits. `Ok(Err(e))` is a malformed document
    /// (the caller reports it with its position); `Err` is a limit.
    pub fn parse<'a>(&self, text: &'a str) -> Result<Result<roxmltree::Document<'a>, roxmltree::Error>, XmlLimitError> {
        self.check_text(text)?;
        let doc = match roxmltree::Document::parse_with_options(text, self.parsing_options()) {
            Ok(doc) => doc,
            Err(roxmltree::Error::NodesLimitReached) => {
                return Err(XmlLimitError::TooManyNodes { limit: self.max_nodes })
            }
            Err(e) => return Ok(Err(e)),
        };
        self.check_depth(&doc)?;
        Ok(Ok(doc))
    }

    /// Checks the nesting depth of a parsed document (roxmltree itself does not recurse, the
    /// parsers after it do).
    pub fn check_depth(&self, doc: &roxmltree::Document<'_>) -> Result<(), XmlLimitError> {
        // Nodes come in document order, a parent before its children: one pass, one slot a node.
        let mut depth_of = vec![0usize; doc.descendants().len()];
        for n in doc.descendants() {
            let parent_depth = n.parent().map_or(0, |p| depth_of[p.id().get_usize()]);
            let depth = parent_depth + usize::from(n.is_element());
            depth_of[n.id().get_usize()] = depth;
            if depth > self.max_depth {
                return Err(XmlLimitError::TooDeep {
                    line: doc.text_pos_at(n.range().start).row,
                    element: crate::limits::shown_name(n.tag_name().name()),
                    limit: self.max_depth,
                });
            }
        }
        Ok(())
    }
}

/// Lines of offsets taken in increasing order, in time linear in the text altogether
/// (`roxmltree::Document::text_pos_at` scans from the start each time: quadratic over a document).
pub struct LineCursor<'a> {
    text: &'a [u8],
    at: usize,
    line: u32,
}

impl<'a> LineCursor<'a> {
    pub fn new(text: &'a str) -> Self {
        LineCursor { text: text.as_bytes(), at: 0, line: 1 }
    }

    /// 1-based line of byte offset `offset`; offsets before the previous one are counted again
    /// from the start.
    pub fn line_of(&mut self, offset: usize) -> u32 {
        if offset < self.at {
            (self.at, self.line) = (0, 1);
        }
        let end = offset.min(self.text.len());
        self.line += self.text[self.at..end].iter().filter(|b| **b == b'\n').count() as u32;
        self.at = end;
        self.line
    }
}

/// 1-based line of byte offset `at`.
fn line_at(text: &str, at: usize) -> u32 {
    text.as_bytes()[..at].iter().filter(|b| **b == b'\n').count() as u32 + 1
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: XmlLimits = XmlLimits { max_bytes: 200, max_nodes: 10, max_depth: 3 };

    #[test]
    fn each_limit_is_named() {
        assert!(SMALL.parse("<a><b><c/></b></a>").unwrap().is_ok());
        assert!(
            matches!(SMALL.parse("<a><b><c><d/></c></b></a>"), Err(XmlLimitError::TooDeep { element, limit: 3, line: 1 }) if element == "d")
        );
        assert!(matches!(SMALL.parse(&"<a/>".repeat(60)), Err(XmlLimitError::TooLarge { bytes: 240, limit: 200 })));
        assert!(matches!(
            SMALL.parse(&format!("<a>{}</a>", "<b/>".repeat(20))),
            Err(XmlLimitError::TooManyNodes { limit: 10 })
        ));
        let dtd = "<?xml version=\"1.0\"?>\n<!DOCTYPE a [\n<!ENTITY e \"x\">]><a>&e;</a>";
        assert!(matches!(SMALL.parse(dtd), Err(XmlLimitError::EntityDeclaration { line: 3 })));
        assert!(SMALL.parse("<!DOCTYPE a><a/>").unwrap().is_ok(), "a DTD without entities is fine");
        assert!(SMALL.parse("<a>").unwrap().is_err(), "malformed XML is the caller's to report");
    }

    #[test]
    fn line_cursor_counts_forward_and_restarts_backward() {
        let mut c = LineCursor::new("a\nb\n\nc");
        assert_eq!((c.line_of(0), c.line_of(2), c.line_of(5), c.line_of(2), c.line_of(99)), (1, 2, 4, 2, 4));
    }
}
