//! Parameter overrides from `--params-file` and `-p`, stored and resolved as rcl and rclcpp do.
//!
//! rcl puts both kinds into one `rcl_params_t` in command-line order: a list of node-name
//! patterns in first-seen order, each with its parameters; a pattern seen again (in a later file
//! or `-p`) is updated in place, a parameter seen again is overwritten in place.
//! rclcpp (`parameter_map_from`, `resolve_parameter_overrides`) then walks the patterns in that
//! order and, for each one matching the node's fully qualified name, sets its parameters, so a
//! later *pattern* wins over an earlier one. Consequence worth knowing: with
//! `a.yaml` = `{/**: a: 1, /node: a: 2}` then `b.yaml` = `{/**: a: 3}`, the node gets 2,
//! because `/**` was first seen before `/node`.

use super::names::{lex, Lexeme};
use crate::ros::params::ParamValue;
use crate::yaml::{parse_documents, type_scalar, Node, Scalar, Typed, YamlError};

/// The key under a node name that holds its parameters.
const PARAMS_KEY: &str = "ros__parameters";

/// A stored parameter value; an empty YAML sequence has no type, which rclcpp only reports (as
/// "No parameter value set") for a node the entry applies to.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Stored {
    Value(ParamValue),
    EmptySequence { origin: String },
}

#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct ParamStore {
    nodes: Vec<(String, Vec<(String, Stored)>)>,
}

impl ParamStore {
    fn set(&mut self, node_pattern: &str, name: &str, value: Stored) {
        let idx = match self.nodes.iter().position(|(n, _)| n == node_pattern) {
            Some(i) => i,
            None => {
                self.nodes.push((node_pattern.to_owned(), Vec::new()));
                self.nodes.len() - 1
            }
        };
        let params = &mut self.nodes[idx].1;
        match params.iter_mut().find(|(n, _)| n == name) {
            Some(slot) => slot.1 = value,
            None => params.push((name.to_owned(), value)),
        }
    }

    /// The node-name patterns with their parameters, in rcl's order.
    pub fn entries(&self) -> impl Iterator<Item = (&str, &[(String, Stored)])> {
        self.nodes.iter().map(|(n, p)| (n.as_str(), p.as_slice()))
    }

    /// The overrides for the node `fqn`, in first-set order, each name once with its final value.
    pub fn resolve(&self, fqn: &str) -> Result<Vec<(String, ParamValue)>, String> {
        let mut out: Vec<(String, ParamValue)> = Vec::new();
        for (pattern, params) in &self.nodes {
            if !node_pattern_matches(pattern, fqn) {
                continue;
            }
            for (name, stored) in params {
                let value = match stored {
                    Stored::Value(v) => v.clone(),
                    Stored::EmptySequence { origin } => {
                        return Err(format!("parameter '{name}' ({origin}) is an empty sequence, which has no type: give at least one element"))
                    }
                };
                match out.iter_mut().find(|(n, _)| n == name) {
                    Some(slot) => slot.1 = value,
                    None => out.push((name.clone(), value)),
                }
            }
        }
        Ok(out)
    }

    /// Adds a `-p [node:]name:=value` rule.
    pub fn add_rule(&mut self, rule: &str) -> Result<(), String> {
        let (node, name, value) = split_param_rule(rule)?;
        let stored = parse_value_text(value).map_err(|e| format!("value '{value}' of '{name}': {}", e.message))?;
        self.set(&node, &name, stored);
        Ok(())
    }

    /// Adds a parameters file's content; `origin` names the file in errors.
    pub fn add_file_text(&mut self, text: &str, origin: &str) -> Result<(), YamlError> {
        for doc in parse_documents(text)? {
            match doc {
                Node::Mapping { entries, .. } => self.node_level(&entries, &mut Vec::new(), origin)?,
                // An empty document (a file of comments only) holds nothing, as in rcl.
                Node::Scalar(s) if s.typed && s.value.is_empty() => {}
                other => {
                    return yaml_err(other.line(), format!("expected a mapping of node names, not a {}", kind(&other)))
                }
            }
        }
        Ok(())
    }

    fn node_level(&mut self, entries: &[(Node, Node)], ns: &mut Vec<String>, origin: &str) -> Result<(), YamlError> {
        for (key, value) in entries {
            let key = scalar_key(key)?;
            // rcl compares with strncmp over the length of "ros__parameters" (a prefix test).
            if key.value.starts_with(PARAMS_KEY) {
                if ns.is_empty() {
                    return yaml_err(key.line, format!("'{PARAMS_KEY}' with no node name above it"));
                }
                let node_name = ns.join("/");
                validate_node_pattern(&node_name).map_err(|m| YamlError { line: key.line, message: m })?;
                match value {
                    Node::Mapping { entries, .. } => self.params_level(&node_name, entries, "", origin)?,
                    other => {
                        return yaml_err(
                            other.line(),
                            format!(
                                "'{PARAMS_KEY}' of '{node_name}' must be a mapping of parameter names, not a {}",
                                kind(other)
                            ),
                        )
                    }
                }
                continue;
            }
            match value {
                Node::Mapping { entries, .. } => {
                    ns.push(key.value.clone());
                    self.node_level(entries, ns, origin)?;
                    ns.pop();
                }
                other => {
                    return yaml_err(other.line(), format!(
                        "'{}' has a {} where a node name or '{PARAMS_KEY}' mapping was expected (values must be under '<node>: {PARAMS_KEY}:')",
                        key.value, kind(other)
                    ))
                }
            }
        }
        Ok(())
    }

    fn params_level(
        &mut self,
        node: &str,
        entries: &[(Node, Node)],
        prefix: &str,
        origin: &str,
    ) -> Result<(), YamlError> {
        for (key, value) in entries {
            let key = scalar_key(key)?;
            let name = if prefix.is_empty() { key.value.clone() } else { format!("{prefix}.{}", key.value) };
            match value {
                Node::Mapping { entries, .. } => self.params_level(node, entries, &name, origin)?,
                Node::Scalar(s) => self.set(node, &name, Stored::Value(scalar_value(s)?)),
                Node::Sequence { items, line } => {
                    let stored = sequence_value(items, *line, &format!("{origin} line {line}"))?;
                    self.set(node, &name, stored);
                }
            }
        }
        Ok(())
    }
}

fn yaml_err<T>(line: usize, message: String) -> Result<T, YamlError> {
    Err(YamlError { line, message })
}

fn kind(node: &Node) -> &'static str {
    match node {
        Node::Scalar(_) => "scalar",
        Node::Sequence { .. } => "sequence",
        Node::Mapping { .. } => "mapping",
    }
}

fn scalar_key(key: &Node) -> Result<&Scalar, YamlError> {
    match key {
        Node::Scalar(s) if s.value.is_empty() => yaml_err(s.line, "empty key".into()),
        Node::Scalar(s) => Ok(s),
        other => yaml_err(other.line(), format!("a {} cannot be a key", kind(other))),
    }
}

fn scalar_value(s: &Scalar) -> Result<ParamValue, YamlError> {
    if s.typed && s.value.is_empty() {
        return yaml_err(s.line, "no value (an empty plain scalar; quote it, \"\", for an empty string)".into());
    }
    Ok(match type_scalar(s) {
        Typed::Bool(b) => ParamValue::Bool(b),
        Typed::Integer(i) => ParamValue::Integer(i),
        Typed::Double(d) => ParamValue::Double(d),
        Typed::String(v) => ParamValue::String(v),
    })
}

/// A sequence of scalars of one type, as rcl requires.
fn sequence_value(items: &[Node], line: usize, origin: &str) -> Result<Stored, YamlError> {
    let mut typed = Vec::with_capacity(items.len());
    for item in items {
        match item {
            Node::Scalar(s) => {
                if s.typed && s.value.is_empty() {
                    return yaml_err(s.line, "empty sequence element".into());
                }
                typed.push((type_scalar(s), s.line));
            }
            other => {
                return yaml_err(
                    other.line(),
                    format!("a {} inside a sequence: parameter arrays hold scalars only", kind(other)),
                )
            }
        }
    }
    let Some((first, _)) = typed.first() else {
        return Ok(Stored::EmptySequence { origin: origin.to_owned() });
    };
    let first_type = first.type_name();
    if let Some((bad, bad_line)) = typed.iter().find(|(t, _)| t.type_name() != first_type) {
        return yaml_err(
            *bad_line,
            format!("sequence elements must have one type: a {} among {}s (line {line})", bad.type_name(), first_type),
        );
    }
    let value = match first {
        Typed::Bool(_) => ParamValue::BoolArray(typed.iter().map(|(t, _)| matches!(t, Typed::Bool(true))).collect()),
        Typed::Integer(_) => ParamValue::IntegerArray(
            typed.iter().filter_map(|(t, _)| if let Typed::Integer(i) = t { Some(*i) } else { None }).collect(),
        ),
        Typed::Double(_) => ParamValue::DoubleArray(
            typed.iter().filter_map(|(t, _)| if let Typed::Double(d) = t { Some(*d) } else { None }).collect(),
        ),
        Typed::String(_) => ParamValue::StringArray(
            typed.iter().filter_map(|(t, _)| if let Typed::String(s) = t { Some(s.clone()) } else { None }).collect(),
        ),
    };
    Ok(Stored::Value(value))
}

/// A `-p` value: one YAML scalar or a flat sequence (rcl's `parse_value_events`).
fn parse_value_text(text: &str) -> Result<Stored, YamlError> {
    let docs = parse_documents(text)?;
    let Some(last) = docs.last() else {
        return yaml_err(1, "no value after ':='".into());
    };
    match last {
        Node::Scalar(s) => Ok(Stored::Value(scalar_value(s)?)),
        Node::Sequence { items, line } => sequence_value(items, *line, "-p"),
        Node::Mapping { line, .. } => {
            yaml_err(*line, "a mapping is not a parameter value (use a scalar or a [sequence])".into())
        }
    }
}

/// Splits `[node:]name:=value` with rcl's grammar: an optional `token:` node prefix (default
/// `/**`), a name of tokens and slashes joined by dots, `:=`, then the YAML value text.
fn split_param_rule(rule: &str) -> Result<(String, String, &str), String> {
    let lexemes = lex(rule);
    let mut pos = 0;
    let mut consumed = 0;
    let mut node = "/**".to_owned();
    if lexemes.first().map(|l| l.0) == Some(Lexeme::Token) && lexemes.get(1).map(|l| l.0) == Some(Lexeme::Colon) {
        node = lexemes[0].1.to_owned();
        consumed = lexemes[0].1.len() + 1;
        pos = 2;
    }
    let name_start = consumed;
    let mut need_part = true;
    loop {
        let Some((lexeme, text)) = lexemes.get(pos) else {
            return Err(format!("'{rule}' has no ':=' (expected [node:]name:=value)"));
        };
        match lexeme {
            Lexeme::Token | Lexeme::ForwardSlash => need_part = false,
            Lexeme::Dot if !need_part => need_part = true,
            Lexeme::Separator if !need_part => break,
            Lexeme::WildOne | Lexeme::WildMulti => {
                return Err(format!("wildcards are not allowed in parameter names ('{rule}')"))
            }
            _ => {
                let what = if need_part {
                    "a parameter name (letters, digits, single '_', '/')"
                } else {
                    "'.', more name, or ':='"
                };
                return Err(format!("expected {what} at '{text}' in '{rule}' (expected [node:]name:=value)"));
            }
        }
        consumed += text.len();
        pos += 1;
    }
    let name = rule[name_start..consumed].to_owned();
    Ok((node, name, &rule[consumed + 2..]))
}

/// rcl_yaml_param_parser's `_validate_name`: `/**`, `/*`, or namespace parts and a node name,
/// each a valid name or a `*` / `**` wildcard.
fn validate_node_pattern(name: &str) -> Result<(), String> {
    if name == "/**" || name == "/*" {
        return Ok(());
    }
    let trimmed = name.strip_prefix('/').unwrap_or(name);
    for (i, part) in trimmed.split('/').enumerate() {
        if part.is_empty() {
            return Err(format!("node name '{name}' has an empty part (repeated or trailing '/')"));
        }
        if part == "*" || part == "**" {
            continue;
        }
        let is_last = i == trimmed.split('/').count() - 1;
        let bad_char = part.chars().find(|c| !(c.is_ascii_alphanumeric() || *c == '_'));
        if bad_char.is_some() || part.as_bytes()[0].is_ascii_digit() {
            let what = if is_last { "node name" } else { "namespace part" };
            return Err(format!("'{part}' in '{name}' is not a valid {what} or wildcard ('*', '**')"));
        }
    }
    Ok(())
}

/// rclcpp's match of a params-file node name against a node's fully qualified name: a leading
/// `/` is added, then `/*` stands for one `/name` and `/**` for any number of them (rclcpp
/// rewrites `/*` to the regex `(/\w+)`, which makes `/**` `(/\w+)*`).
pub(crate) fn node_pattern_matches(pattern: &str, fqn: &str) -> bool {
    let pattern = if pattern.starts_with('/') { pattern.to_owned() } else { format!("/{pattern}") };
    let mut parts = Vec::new();
    let mut rest = pattern.as_str();
    while !rest.is_empty() {
        if let Some(r) = rest.strip_prefix("/**") {
            parts.push(Part::Many);
            rest = r;
        } else if let Some(r) = rest.strip_prefix("/*") {
            parts.push(Part::One);
            rest = r;
        } else {
            let c = rest.chars().next().unwrap_or('/');
            parts.push(Part::Char(c));
            rest = &rest[c.len_utf8()..];
        }
    }
    matches_from(&parts, fqn.as_bytes())
}

#[derive(Clone, Copy)]
enum Part {
    Char(char),
    One,
    Many,
}

/// Backtracking match; `\w` is `[A-Za-z0-9_]` as in ECMAScript regexes.
fn matches_from(parts: &[Part], s: &[u8]) -> bool {
    let word = |b: &u8| b.is_ascii_alphanumeric() || *b == b'_';
    match parts.first() {
        None => s.is_empty(),
        Some(Part::Char(c)) => {
            let mut buf = [0u8; 4];
            let enc = c.encode_utf8(&mut buf).as_bytes();
            s.starts_with(enc) && matches_from(&parts[1..], &s[enc.len()..])
        }
        Some(Part::One) => {
            if s.first() != Some(&b'/') {
                return false;
            }
            let run = s[1..].iter().take_while(|b| word(b)).count();
            (1..=run).rev().any(|n| matches_from(&parts[1..], &s[1 + n..]))
        }
        Some(Part::Many) => {
            if matches_from(&parts[1..], s) {
                return true;
            }
            if s.first() != Some(&b'/') {
                return false;
            }
            let run = s[1..].iter().take_while(|b| word(b)).count();
            (1..=run).rev().any(|n| matches_from(parts, &s[1 + n..]))
        }
    }
}
