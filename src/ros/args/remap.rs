//! Remap rules (`-r [node:]from:=to`), parsed and applied as rcl does (`arguments.c`'s
//! `_rcl_parse_remap_*` recursive descent, `remap.c`'s first-match lookup).

use super::names::{expand_topic_name, lex, Lexeme};

/// What a remap rule renames.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RemapKind {
    /// `from:=to`: topics and services.
    Name { topics: bool, services: bool, from: String },
    /// `__node:=new_name` (or `__name:=`).
    NodeName,
    /// `__ns:=/new/ns`.
    Namespace,
}

/// One `-r` rule, in command-line order (the first matching rule wins).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RemapRule {
    /// `nodename:` prefix: the rule applies only to the node of that name.
    pub node: Option<String>,
    pub kind: RemapKind,
    /// Right-hand side as written (expanded against the node when applied, for names).
    pub to: String,
}

impl RemapRule {
    /// Parses one rule; the error says what was expected.
    pub fn parse(rule: &str) -> Result<RemapRule, String> {
        let lexemes = lex(rule);
        let mut p = Cursor { lexemes: &lexemes, pos: 0 };
        let mut node = None;
        if p.peek() == Some(Lexeme::Token) && p.peek_at(1) == Some(Lexeme::Colon) {
            node = Some(p.take().to_owned());
            p.take();
        }
        let parsed = match p.peek() {
            Some(Lexeme::Node) => {
                p.take();
                p.expect(Lexeme::Separator, "':=' after '__node'")?;
                if p.peek() != Some(Lexeme::Token) {
                    return Err(
                        "a node name (letters, digits, single '_', not starting with a digit) after '__node:='".into(),
                    );
                }
                let to = p.take().to_owned();
                RemapRule { node, kind: RemapKind::NodeName, to }
            }
            Some(Lexeme::Ns) => {
                p.take();
                p.expect(Lexeme::Separator, "':=' after '__ns'")?;
                let to = p.fully_qualified_namespace()?;
                RemapRule { node, kind: RemapKind::Namespace, to }
            }
            _ => {
                let (topics, services) = match p.peek() {
                    Some(Lexeme::UrlTopic) => (true, false),
                    Some(Lexeme::UrlService) => (false, true),
                    _ => (true, true),
                };
                if !(topics && services) {
                    p.take();
                }
                let from = p.name(true)?;
                p.expect(Lexeme::Separator, "':=' between the name to match and its replacement")?;
                let to = p.name(false)?;
                RemapRule { node, kind: RemapKind::Name { topics, services, from }, to }
            }
        };
        if let Some(extra) = p.rest() {
            return Err(format!("nothing after the rule, found '{extra}'"));
        }
        Ok(parsed)
    }

    /// True if the rule's node filter admits `node_name`.
    fn applies_to(&self, node_name: &str) -> bool {
        self.node.as_deref().is_none_or(|n| n == node_name)
    }
}

/// The replacement a list of rules gives a node's name, if any (first match wins).
pub(crate) fn remapped_node_name<'a>(rules: &'a [RemapRule], original_name: &str) -> Option<&'a str> {
    rules.iter().find(|r| r.kind == RemapKind::NodeName && r.applies_to(original_name)).map(|r| r.to.as_str())
}

/// The replacement namespace; rcl filters `node:__ns:=` by the already remapped node name.
pub(crate) fn remapped_namespace<'a>(rules: &'a [RemapRule], node_name: &str) -> Option<&'a str> {
    rules.iter().find(|r| r.kind == RemapKind::Namespace && r.applies_to(node_name)).map(|r| r.to.as_str())
}

/// Applies the first rule matching the fully qualified `name`; `None` if no rule matches.
/// `service` selects service rules instead of topic rules.
pub(crate) fn remap_name(
    rules: &[RemapRule],
    name: &str,
    node_name: &str,
    namespace: &str,
    service: bool,
) -> Option<String> {
    for rule in rules {
        let RemapKind::Name { topics, services, from } = &rule.kind else { continue };
        if !(if service { *services } else { *topics }) || !rule.applies_to(node_name) {
            continue;
        }
        // rcl skips a rule whose match side does not expand for this node.
        let Ok(expanded_from) = expand_topic_name(from, node_name, namespace) else { continue };
        if expanded_from == name {
            // A replacement that cannot expand (it was validated at parse time, so only a
            // substitution could fail) leaves the name unchanged rather than inventing one.
            return expand_topic_name(&rule.to, node_name, namespace).ok();
        }
    }
    None
}

struct Cursor<'a, 's> {
    lexemes: &'a [(Lexeme, &'s str)],
    pos: usize,
}

impl<'s> Cursor<'_, 's> {
    fn peek(&self) -> Option<Lexeme> {
        self.peek_at(0)
    }
    fn peek_at(&self, k: usize) -> Option<Lexeme> {
        self.lexemes.get(self.pos + k).map(|l| l.0)
    }
    fn take(&mut self) -> &'s str {
        let text = self.lexemes[self.pos].1;
        self.pos += 1;
        text
    }
    fn rest(&self) -> Option<String> {
        (self.pos < self.lexemes.len()).then(|| self.lexemes[self.pos..].iter().map(|l| l.1).collect())
    }
    fn found(&self) -> String {
        match self.lexemes.get(self.pos) {
            None => "the end of the rule".into(),
            Some((_, text)) => format!("'{text}'"),
        }
    }
    fn expect(&mut self, lexeme: Lexeme, what: &str) -> Result<(), String> {
        if self.peek() == Some(lexeme) {
            self.take();
            Ok(())
        } else {
            Err(format!("{what}, found {}", self.found()))
        }
    }

    /// `[~/ | /] token (/ token)*` up to `:=` (match side) or the end (replacement side).
    fn name(&mut self, match_side: bool) -> Result<String, String> {
        let start = self.pos;
        if matches!(self.peek(), Some(Lexeme::TildeSlash | Lexeme::ForwardSlash)) {
            self.take();
        }
        loop {
            match self.peek() {
                Some(Lexeme::Token) => {
                    self.take();
                }
                Some(Lexeme::WildOne | Lexeme::WildMulti) if match_side => {
                    return Err("a name: wildcards '*' and '**' are not implemented in rcl remap rules".into())
                }
                Some(Lexeme::Backreference) if !match_side => {
                    return Err("a name: backreferences are not implemented in rcl remap rules".into())
                }
                _ => return Err(format!("a name token (letters, digits, single '_'), found {}", self.found())),
            }
            match self.peek() {
                Some(Lexeme::ForwardSlash) => {
                    self.take();
                }
                Some(Lexeme::Separator) if match_side => break,
                None if !match_side => break,
                _ => {
                    return Err(format!(
                        "'/' or {}, found {}",
                        if match_side { "':='" } else { "the end" },
                        self.found()
                    ))
                }
            }
        }
        Ok(self.lexemes[start..self.pos].iter().map(|l| l.1).collect())
    }

    /// `/` or `(/ token)+`.
    fn fully_qualified_namespace(&mut self) -> Result<String, String> {
        let start = self.pos;
        let want = "a fully qualified namespace ('/' or '/a/b')";
        if self.peek() != Some(Lexeme::ForwardSlash) {
            return Err(format!("{want}, found {}", self.found()));
        }
        self.take();
        if self.peek().is_some() {
            loop {
                if self.peek() != Some(Lexeme::Token) {
                    return Err(format!("{want}, found {}", self.found()));
                }
                self.take();
                match self.peek() {
                    None => break,
                    Some(Lexeme::ForwardSlash) => {
                        self.take();
                    }
                    Some(_) => return Err(format!("{want}, found {}", self.found())),
                }
            }
        }
        Ok(self.lexemes[start..self.pos].iter().map(|l| l.1).collect())
    }
}
