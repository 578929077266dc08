//! ROS 2 names: the lexer rcl uses for command-line rules, and validation / expansion of node
//! names, namespaces and topic names.
//!
//! Follows rcl's `lexer.c` (lexeme set and the token pattern
//! `(([a-zA-Z](_)?)|_)([0-9a-zA-Z](_)?)*`), `rcl_expand_topic_name` and rmw's
//! `rmw_validate_node_name` / `rmw_validate_namespace`.

/// Longest node name rmw accepts.
const NODE_NAME_MAX_LEN: usize = 255;

/// A lexeme of rcl's command-line lexer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Lexeme {
    /// `~/`
    TildeSlash,
    /// `rosservice://`
    UrlService,
    /// `rostopic://`
    UrlTopic,
    /// `:`
    Colon,
    /// `__node` or `__name`
    Node,
    /// `__ns`
    Ns,
    /// `:=`
    Separator,
    /// `\1` .. `\9`
    Backreference,
    /// A name between slashes.
    Token,
    /// `/`
    ForwardSlash,
    /// `*`
    WildOne,
    /// `**`
    WildMulti,
    /// `.`
    Dot,
    /// Text that starts no valid lexeme.
    Invalid,
}

/// `s` split into lexemes with their text; stops after the first [`Lexeme::Invalid`].
pub(crate) fn lex(s: &str) -> Vec<(Lexeme, &str)> {
    let mut out = Vec::new();
    let mut rest = s;
    while !rest.is_empty() {
        let (lexeme, len) = next_lexeme(rest);
        // `len` is always at least one character and on a char boundary.
        let (text, tail) = rest.split_at(len);
        out.push((lexeme, text));
        if lexeme == Lexeme::Invalid {
            break;
        }
        rest = tail;
    }
    out
}

fn next_lexeme(s: &str) -> (Lexeme, usize) {
    const FIXED: [(&str, Lexeme); 8] = [
        ("rosservice://", Lexeme::UrlService),
        ("rostopic://", Lexeme::UrlTopic),
        (":=", Lexeme::Separator),
        ("~/", Lexeme::TildeSlash),
        ("**", Lexeme::WildMulti),
        (":", Lexeme::Colon),
        ("*", Lexeme::WildOne),
        ("/", Lexeme::ForwardSlash),
    ];
    // "rostopic" / "rosservice" without "://" are ordinary tokens: check the URL forms first.
    for (text, lexeme) in FIXED {
        if s.starts_with(text) {
            return (lexeme, text.len());
        }
    }
    let bytes = s.as_bytes();
    if bytes[0] == b'.' {
        return (Lexeme::Dot, 1);
    }
    if bytes[0] == b'\\' && bytes.len() > 1 && (b'1'..=b'9').contains(&bytes[1]) {
        return (Lexeme::Backreference, 2);
    }
    let run = bytes.iter().take_while(|b| b.is_ascii_alphanumeric() || **b == b'_').count();
    if run == 0 {
        let len = s.chars().next().map_or(1, char::len_utf8);
        return (Lexeme::Invalid, len);
    }
    let word = &s[..run];
    let lexeme = match word {
        "__node" | "__name" => Lexeme::Node,
        "__ns" => Lexeme::Ns,
        _ if is_token(word) => Lexeme::Token,
        _ => Lexeme::Invalid,
    };
    (lexeme, run)
}

/// True if `s` matches rcl's token pattern: letters, digits and single underscores, not starting
/// with a digit.
pub(crate) fn is_token(s: &str) -> bool {
    let b = s.as_bytes();
    if b.is_empty() || b[0].is_ascii_digit() {
        return false;
    }
    b.iter().all(|c| c.is_ascii_alphanumeric() || *c == b'_') && !s.contains("__")
}

/// rmw's node-name rule: non-empty, `[A-Za-z0-9_]`, not starting with a digit, at most 255 chars.
pub fn validate_node_name(name: &str) -> Result<(), String> {
    if name.is_empty() {
        return Err("node name is empty".into());
    }
    if let Some(c) = name.chars().find(|c| !(c.is_ascii_alphanumeric() || *c == '_')) {
        return Err(format!("node name '{name}' has the character '{c}' (allowed: letters, digits, '_')"));
    }
    if name.as_bytes()[0].is_ascii_digit() {
        return Err(format!("node name '{name}' starts with a digit"));
    }
    if name.len() > NODE_NAME_MAX_LEN {
        return Err(format!("node name '{name}' is longer than {NODE_NAME_MAX_LEN} characters"));
    }
    Ok(())
}

/// rmw's namespace rule: `/`, or `/token(/token)*` without a trailing slash.
pub fn validate_namespace(ns: &str) -> Result<(), String> {
    if ns == "/" {
        return Ok(());
    }
    validate_fully_qualified(ns).map_err(|why| format!("namespace '{ns}' {why}"))
}

/// rmw's fully-qualified topic rule, shared by namespaces and expanded topic names.
fn validate_fully_qualified(name: &str) -> Result<(), String> {
    if !name.starts_with('/') {
        return Err("is not absolute (must start with '/')".into());
    }
    if name.len() > 1 && name.ends_with('/') {
        return Err("ends with '/'".into());
    }
    for part in name[1..].split('/') {
        if part.is_empty() {
            return Err("has an empty part ('//')".into());
        }
        if let Some(c) = part.chars().find(|c| !(c.is_ascii_alphanumeric() || *c == '_')) {
            return Err(format!("has the character '{c}' (allowed: letters, digits, '_', '/')"));
        }
        if part.as_bytes()[0].is_ascii_digit() {
            return Err(format!("has the part '{part}' starting with a digit"));
        }
    }
    Ok(())
}

/// The fully qualified name of a node: `/ns/name` (or `/name` in the root namespace).
pub fn node_fqn(name: &str, namespace: &str) -> String {
    if namespace.ends_with('/') {
        format!("{namespace}{name}")
    } else {
        format!("{namespace}/{name}")
    }
}

/// Expands a topic or service name to a fully qualified one, as `rcl_expand_topic_name` does:
/// `~` is the node's FQN, a relative name is put under the node's namespace, and the
/// substitutions `{node}`, `{ns}` and `{namespace}` are replaced. The result is validated.
pub fn expand_topic_name(name: &str, node_name: &str, namespace: &str) -> Result<String, String> {
    if name.is_empty() {
        return Err("topic name is empty".into());
    }
    let fqn = node_fqn(node_name, namespace);
    let substituted = name.replace("{node}", node_name).replace("{namespace}", namespace).replace("{ns}", namespace);
    if substituted.contains(['{', '}']) {
        return Err(format!(
            "topic name '{name}' has an unknown substitution (known: {{node}}, {{ns}}, {{namespace}})"
        ));
    }
    let expanded = if substituted == "~" {
        fqn
    } else if let Some(rest) = substituted.strip_prefix("~/") {
        format!("{fqn}/{rest}")
    } else if substituted.contains('~') {
        return Err(format!("topic name '{name}' has '~' other than as its leading '~' or '~/'"));
    } else if substituted.starts_with('/') {
        substituted
    } else if namespace == "/" {
        format!("/{substituted}")
    } else {
        format!("{namespace}/{substituted}")
    };
    validate_fully_qualified(&expanded).map_err(|why| format!("topic name '{name}' (expanded: '{expanded}') {why}"))?;
    Ok(expanded)
}
