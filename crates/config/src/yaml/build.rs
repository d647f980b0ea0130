//! The tree of one document, built from `saphyr-parser`'s events: frames
//! for the open collections, anchors and what an alias of each costs, and
//! the bounds no input may pass ([`MAX_NODES`], [`MAX_DEPTH`]).

use std::collections::HashMap;

use saphyr_parser::{Event, Parser, ScalarStyle, Span, Tag};

use super::error::YamlError;
use super::merge::{merge, Key};
use super::resolve::scalar;
use super::tree::{Node, Pos, Value};

/// Most nodes one document may expand to, aliases included.
pub const MAX_NODES: usize = 1_000_000;
/// Deepest nesting of collections.
pub const MAX_DEPTH: usize = 256;

/// Parses one YAML document (an empty text is [`Value::Null`]).
pub fn parse(text: &str) -> Result<Node, YamlError> {
    let mut b = Builder::default();
    let mut parser = Parser::new_from_str(text);
    while let Some(event) = parser.next_event() {
        let (event, span) =
            event.map_err(|e| YamlError::at(pos(e.marker()), "", e.info().to_owned()))?;
        if let Some(done) = b.event(event, span)? {
            return Ok(done);
        }
    }
    Ok(b.root.unwrap_or(Node {
        value: Value::Null,
        pos: Pos { line: 1, column: 1 },
    }))
}

fn pos(m: &saphyr_parser::Marker) -> Pos {
    Pos {
        line: m.line(),
        column: m.col() + 1,
    }
}

enum Frame {
    Seq {
        items: Vec<Node>,
        pos: Pos,
        anchor: usize,
    },
    Map {
        entries: Vec<(Key, Node)>,
        key: Option<Key>,
        pos: Pos,
        anchor: usize,
    },
}

#[derive(Default)]
struct Builder {
    stack: Vec<Frame>,
    /// Anchored nodes, with their node count (what an alias costs).
    anchors: HashMap<usize, (Node, usize)>,
    nodes: usize,
    documents: usize,
    root: Option<Node>,
}

impl Builder {
    /// Takes one event; `Some` once the stream is complete.
    fn event(&mut self, event: Event<'_>, span: Span) -> Result<Option<Node>, YamlError> {
        let at = pos(&span.start);
        match event {
            Event::StreamEnd => {
                return Ok(Some(self.root.take().unwrap_or(Node {
                    value: Value::Null,
                    pos: Pos { line: 1, column: 1 },
                })))
            }
            Event::DocumentStart(_) => {
                self.documents += 1;
                if self.documents > 1 {
                    return Err(YamlError::at(
                        at,
                        "",
                        "a second document: MIA reads one document per file",
                    ));
                }
            }
            Event::StreamStart | Event::DocumentEnd | Event::Nothing => {}
            Event::SequenceStart(anchor, tag) => {
                self.collection_tag(tag.as_deref(), "seq", at)?;
                self.open(at)?;
                self.stack.push(Frame::Seq {
                    items: Vec::new(),
                    pos: at,
                    anchor,
                });
            }
            Event::MappingStart(anchor, tag) => {
                self.collection_tag(tag.as_deref(), "map", at)?;
                self.open(at)?;
                self.stack.push(Frame::Map {
                    entries: Vec::new(),
                    key: None,
                    pos: at,
                    anchor,
                });
            }
            Event::SequenceEnd => {
                let Some(Frame::Seq { items, pos, anchor }) = self.stack.pop() else {
                    return Err(YamlError::at(at, "", "unbalanced sequence end"));
                };
                let node = Node {
                    value: Value::Seq(items),
                    pos,
                };
                self.finish(node, anchor, at)?;
            }
            Event::MappingEnd => {
                let Some(Frame::Map {
                    entries,
                    pos,
                    anchor,
                    ..
                }) = self.stack.pop()
                else {
                    return Err(YamlError::at(at, "", "unbalanced mapping end"));
                };
                let node = Node {
                    value: Value::Map(merge(entries)?),
                    pos,
                };
                self.finish(node, anchor, at)?;
            }
            Event::Scalar(text, style, anchor, tag) => {
                if let Some(Frame::Map { key: k @ None, .. }) = self.stack.last_mut() {
                    if tag.is_some() {
                        return Err(YamlError::at(at, "", "a tagged mapping key"));
                    }
                    *k = Some(Key {
                        merge: style == ScalarStyle::Plain && text == "<<",
                        name: text.to_string(),
                        pos: at,
                    });
                    if anchor > 0 {
                        let node = Node {
                            value: Value::Str(text.into_owned()),
                            pos: at,
                        };
                        self.anchors.insert(anchor, (node, 1));
                    }
                    self.count(1, at)?;
                    return Ok(None);
                }
                let value = scalar(&text, style, tag.as_deref())
                    .map_err(|m| YamlError::at(at, "", format!("{text:?}: {m}")))?;
                self.count(1, at)?;
                let node = Node { value, pos: at };
                self.finish(node, anchor, at)?;
            }
            Event::Alias(id) => {
                let Some((node, n)) = self.anchors.get(&id) else {
                    return Err(YamlError::at(at, "", "an alias of an unknown anchor"));
                };
                let (mut node, n) = (node.clone(), *n);
                self.count(n, at)?;
                if let Some(Frame::Map { key: k @ None, .. }) = self.stack.last_mut() {
                    let name = match &node.value {
                        Value::Str(s) => s.clone(),
                        Value::Int(i) => i.to_string(),
                        Value::Float(f) => f.to_string(),
                        Value::Bool(b) => b.to_string(),
                        Value::Null => "null".into(),
                        _ => return Err(YamlError::at(at, "", "a mapping key must be a scalar")),
                    };
                    *k = Some(Key {
                        name,
                        pos: at,
                        merge: false,
                    });
                    return Ok(None);
                }
                node.pos = at;
                self.finish(node, 0, at)?;
            }
        }
        Ok(None)
    }

    /// A collection starts: it cannot be a key, and nesting is bounded.
    fn open(&mut self, at: Pos) -> Result<(), YamlError> {
        if let Some(Frame::Map { key: None, .. }) = self.stack.last() {
            return Err(YamlError::at(
                at,
                "",
                "a mapping key must be a scalar, not a collection",
            ));
        }
        if self.stack.len() >= MAX_DEPTH {
            return Err(YamlError::at(
                at,
                "",
                format!("nested deeper than {MAX_DEPTH} levels"),
            ));
        }
        self.count(1, at)
    }

    fn collection_tag(&self, tag: Option<&Tag>, kind: &str, at: Pos) -> Result<(), YamlError> {
        match tag {
            None => Ok(()),
            Some(t) if t.is_yaml_core_schema() && t.suffix == kind => Ok(()),
            Some(t) => Err(YamlError::at(
                at,
                "",
                format!("tag {t} is not supported (PyYAML's safe_load refuses it too)"),
            )),
        }
    }

    fn count(&mut self, n: usize, at: Pos) -> Result<(), YamlError> {
        self.nodes = self.nodes.saturating_add(n);
        if self.nodes > MAX_NODES {
            return Err(YamlError::at(
                at,
                "",
                format!("more than {MAX_NODES} nodes (aliases included)"),
            ));
        }
        Ok(())
    }

    /// A complete node goes to its parent (or becomes the document).
    fn finish(&mut self, node: Node, anchor: usize, at: Pos) -> Result<(), YamlError> {
        if anchor > 0 {
            let n = count_nodes(&node);
            self.anchors.insert(anchor, (node.clone(), n));
        }
        match self.stack.last_mut() {
            None => self.root = Some(node),
            Some(Frame::Seq { items, .. }) => items.push(node),
            Some(Frame::Map { entries, key, .. }) => {
                let Some(k) = key.take() else {
                    return Err(YamlError::at(at, "", "a value without a key"));
                };
                entries.push((k, node));
            }
        }
        Ok(())
    }
}

fn count_nodes(n: &Node) -> usize {
    1 + match &n.value {
        Value::Seq(items) => items.iter().map(count_nodes).sum(),
        Value::Map(entries) => entries.iter().map(|e| 1 + count_nodes(&e.value)).sum(),
        _ => 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(text: &str) -> Value {
        parse(text).unwrap().value
    }

    #[test]
    fn positions_are_one_based() {
        let doc = parse("a:\n  b: [1, x]\n").unwrap();
        let b = doc.get("a").unwrap().entry("b").unwrap();
        assert_eq!(b.key_pos, Pos { line: 2, column: 3 });
        let Value::Seq(items) = &b.value.value else {
            panic!()
        };
        assert_eq!(
            items[1].pos,
            Pos {
                line: 2,
                column: 10
            }
        );
    }

    #[test]
    fn merge_keys_follow_pyyaml() {
        let doc =
            parse("a: &a {x: 1, y: 2}\nb: &b {y: 3, z: 4}\nc:\n  <<: [*a, *b]\n  z: 5\n").unwrap();
        let c = doc.get("c").unwrap();
        let got: Vec<(String, Value)> = match &c.value {
            Value::Map(m) => m
                .iter()
                .map(|e| (e.key.clone(), e.value.value.clone()))
                .collect(),
            _ => panic!(),
        };
        // `a` wins over `b`, the mapping's own `z` over both.
        assert_eq!(
            got,
            [
                ("y".to_string(), Value::Int(2)),
                ("z".to_string(), Value::Int(5)),
                ("x".to_string(), Value::Int(1)),
            ]
        );
    }

    #[test]
    fn bounded_and_refusing() {
        // Each level doubles the nodes an alias copies.
        let mut text = String::from("a0: &a0 [x, x, x, x, x, x, x, x, x, x]\n");
        for i in 1..12 {
            let prev = i - 1;
            text.push_str(&format!(
                "a{i}: &a{i} [*a{prev}, *a{prev}, *a{prev}, *a{prev}, *a{prev}, *a{prev}, *a{prev}, *a{prev}, *a{prev}, *a{prev}]\n"
            ));
        }
        let e = parse(&text).unwrap_err();
        assert!(e.message.contains("nodes"), "{e}");
        let deep = "- ".repeat(MAX_DEPTH + 1) + "x\n";
        assert!(parse(&deep).unwrap_err().message.contains("nested"));
        for (text, line) in [
            ("a: 1\n---\nb: 2\n", 2),
            ("a: 1\na: 2\n", 2),
            ("a: *nope\n", 1),
            ("a: !!python/tuple [1]\n", 1),
            ("a: !!int x\n", 1),
            ("? [1, 2]\n: x\n", 1),
            ("a: [1, 2\n", 2),
            ("a: 0b_\n", 1),
            ("a: 99999999999999999999\n", 1),
        ] {
            let e = parse(text).unwrap_err();
            assert_eq!(e.pos.line, line, "{text:?}: {e}");
        }
        assert_eq!(v(""), Value::Null);
        assert_eq!(v("a: !!str 12").entry_value("a"), Value::Str("12".into()));
        assert_eq!(v("a: !!float 1").entry_value("a"), Value::Float(1.0));
        assert_eq!(
            v("a: |\n  two\n  lines\n").entry_value("a"),
            Value::Str("two\nlines\n".into())
        );
    }

    impl Value {
        fn entry_value(&self, k: &str) -> Value {
            match self {
                Value::Map(m) => m.iter().find(|e| e.key == k).unwrap().value.value.clone(),
                _ => panic!(),
            }
        }
    }
}
