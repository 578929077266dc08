//! RIHS01 type hashes (REP 2011, "type description distribution"): what Jazzy's rosbag2 writes
//! as a topic's `type_description_hash` and what Jazzy's RMWs compare to tell two types with one
//! name apart.
//!
//! The hash is the SHA-256 of a JSON text of the type's description: the type's fields (name,
//! type id, array capacity, string bound, nested type name) and, sorted by name, every type it
//! references directly or not. Constants and default values are not part of it. The JSON is
//! written exactly as rosidl writes it (Python's `json.dumps` with its default separators
//! `", "` and `": "`), since one byte of difference changes the hash.

use sha2::{Digest, Sha256};

use super::definitions::{definition, full_type_name, PRIMITIVES};

/// `RIHS01_<64 hex digits>` for a known message type (`pkg/msg/Type`), or `None` when the type
/// or a type it uses has no definition in [`super::definitions`] or a field cannot be read.
pub fn rihs01(type_name: &str) -> Option<String> {
    let main = full_type_name(type_name, "");
    let mut described: Vec<(String, String)> = Vec::new();
    let mut pending = vec![main.clone()];
    while let Some(ty) = pending.pop() {
        if described.iter().any(|(n, _)| *n == ty) {
            continue;
        }
        let pkg = ty.split('/').next().unwrap_or("");
        let mut fields = Vec::new();
        for line in definition(&ty)?.lines() {
            let Some(field) = parse_field(line, pkg)? else { continue };
            if !field.nested.is_empty() {
                pending.push(field.nested.clone());
            }
            fields.push(field);
        }
        if fields.is_empty() {
            // An empty message gets the placeholder member rosidl adds to every empty struct.
            fields.push(Field {
                name: "structure_needs_at_least_one_member".into(),
                type_id: type_id("uint8")?,
                capacity: 0,
                string_capacity: 0,
                nested: String::new(),
            });
        }
        described.push((ty.clone(), struct_json(&ty, &fields)));
    }
    let own = described.iter().find(|(n, _)| *n == main)?.1.clone();
    let mut referenced: Vec<&(String, String)> = described.iter().filter(|(n, _)| *n != main).collect();
    referenced.sort_by(|x, y| x.0.cmp(&y.0));
    let refs: Vec<&str> = referenced.iter().map(|(_, j)| j.as_str()).collect();
    let json = format!("{{\"type_description\": {own}, \"referenced_type_descriptions\": [{}]}}", refs.join(", "));
    let digest = Sha256::digest(json.as_bytes());
    Some(format!("RIHS01_{}", digest.iter().map(|b| format!("{b:02x}")).collect::<String>()))
}

/// One field of a type description.
struct Field {
    name: String,
    type_id: u8,
    /// Array length or sequence bound (0: none).
    capacity: u64,
    /// Bound of a `string<=N` (0: none).
    string_capacity: u64,
    /// `pkg/msg/Type` of a nested message, empty for primitives.
    nested: String,
}

/// Field type ids of `type_description_interfaces/msg/FieldType`: primitives, then +48 for a
/// fixed array, +96 for a bounded sequence, +144 for an unbounded one.
fn type_id(primitive: &str) -> Option<u8> {
    Some(match primitive {
        "int8" => 2,
        "uint8" => 3,
        "int16" => 4,
        "uint16" => 5,
        "int32" => 6,
        "uint32" => 7,
        "int64" => 8,
        "uint64" => 9,
        "float32" => 10,
        "float64" => 11,
        "char" => 13,
        "bool" => 15,
        "byte" => 16,
        "string" => 17,
        "wstring" => 18,
        _ => return None,
    })
}

const NESTED: u8 = 1;
const BOUNDED_STRING: u8 = 21;
const BOUNDED_WSTRING: u8 = 22;

/// Reads one definition line: `Ok(None)`-like `Some(None)` for blank lines, comments and
/// constants, `None` for a line that cannot be read.
fn parse_field(line: &str, pkg: &str) -> Option<Option<Field>> {
    let line = line.split('#').next().unwrap_or("").trim();
    if line.is_empty() {
        return Some(None);
    }
    let mut words = line.split_whitespace();
    let (ty, name) = (words.next()?, words.next()?);
    if name.contains('=') || words.next().is_some_and(|w| w.starts_with('=')) {
        return Some(None); // a constant
    }
    let (base, suffix) = match ty.find('[') {
        Some(i) => (&ty[..i], Some(ty[i + 1..].strip_suffix(']')?)),
        None => (ty, None),
    };
    let (base, string_capacity) = match base.split_once("<=") {
        Some((b, n)) => (b, n.parse().ok()?),
        None => (base, 0),
    };
    let (mut id, nested) = if PRIMITIVES.contains(&base) {
        let id = match (base, string_capacity) {
            ("string", n) if n > 0 => BOUNDED_STRING,
            ("wstring", n) if n > 0 => BOUNDED_WSTRING,
            _ => type_id(base)?,
        };
        (id, String::new())
    } else {
        (NESTED, full_type_name(base, pkg))
    };
    let capacity = match suffix {
        None => 0,
        Some("") => {
            id += 144;
            0
        }
        Some(bound) => match bound.strip_prefix("<=") {
            Some(n) => {
                id += 96;
                n.parse().ok()?
            }
            None => {
                id += 48;
                bound.parse().ok()?
            }
        },
    };
    Some(Some(Field { name: name.to_string(), type_id: id, capacity, string_capacity, nested }))
}

/// `{"type_name": ..., "fields": [...]}` as `json.dumps` writes it. Names are ROS identifiers
/// and type names (letters, digits, `_`, `/`), which JSON writes unescaped.
fn struct_json(type_name: &str, fields: &[Field]) -> String {
    let fields: Vec<String> = fields
        .iter()
        .map(|f| {
            format!(
                "{{\"name\": \"{}\", \"type\": {{\"type_id\": {}, \"capacity\": {}, \"string_capacity\": {}, \"nested_type_name\": \"{}\"}}}}",
                f.name, f.type_id, f.capacity, f.string_capacity, f.nested
            )
        })
        .collect();
    format!("{{\"type_name\": \"{type_name}\", \"fields\": [{}]}}", fields.join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The hash Jazzy's rosidl gives `std_msgs/msg/String` (as printed by `ros2 topic info -v`
    /// and stored in Jazzy bags); the hashes of every type against `rosbags` are in
    /// `tests/msg_definitions.rs`.
    #[test]
    fn std_msgs_string_has_the_jazzy_hash() {
        assert_eq!(
            rihs01("std_msgs/msg/String").as_deref(),
            Some("RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18")
        );
    }

    #[test]
    fn field_forms() {
        let f = parse_field("uint8[4] a", "p").unwrap().unwrap();
        assert_eq!((f.type_id, f.capacity), (3 + 48, 4));
        let f = parse_field("float64[<=3] a", "p").unwrap().unwrap();
        assert_eq!((f.type_id, f.capacity), (11 + 96, 3));
        let f = parse_field("string<=5[] a", "p").unwrap().unwrap();
        assert_eq!((f.type_id, f.capacity, f.string_capacity), (21 + 144, 0, 5));
        let f = parse_field("Point p # comment", "geometry_msgs").unwrap().unwrap();
        assert_eq!((f.type_id, f.nested.as_str()), (1, "geometry_msgs/msg/Point"));
        assert!(parse_field("int32 X=3", "p").unwrap().is_none());
        assert!(parse_field("float64 w 1", "p").unwrap().is_some(), "a default value is a field");
        assert!(parse_field("uint8[x] a", "p").is_none());
        assert!(rihs01("no_such/msg/Type").is_none());
    }
}
