//! The SSD's XML as a tree of elements with their namespaces resolved: SSP files from other
//! tools bind the standard's namespaces to any prefix (or none).

use super::xml_err;
use crate::error::Result;
use quick_xml::events::Event;
use quick_xml::name::ResolveResult;
use quick_xml::reader::NsReader;
use std::path::Path;

/// An element of the SSD, namespaces resolved.
#[derive(Debug, Clone, Default)]
pub(super) struct Node {
    pub(super) ns: String,
    pub(super) name: String,
    attrs: Vec<(String, String)>,
    pub(super) children: Vec<Node>,
    pub(super) line: usize,
}

impl Node {
    pub(super) fn attr(&self, name: &str) -> Option<&str> {
        self.attrs.iter().find(|(k, _)| k == name).map(|(_, v)| v.as_str())
    }

    pub(super) fn is(&self, ns: &str, name: &str) -> bool {
        self.ns == ns && self.name == name
    }

    pub(super) fn child(&self, ns: &str, name: &str) -> Option<&Node> {
        self.children.iter().find(|c| c.is(ns, name))
    }

    pub(super) fn all<'a>(&'a self, ns: &'a str, name: &'a str) -> impl Iterator<Item = &'a Node> + 'a {
        self.children.iter().filter(move |c| c.is(ns, name))
    }

    /// Every element below, depth first.
    pub(super) fn descendants(&self) -> Vec<&Node> {
        let mut out = Vec::new();
        let mut stack: Vec<&Node> = self.children.iter().rev().collect();
        while let Some(n) = stack.pop() {
            out.push(n);
            stack.extend(n.children.iter().rev());
        }
        out
    }
}

const MAX_DEPTH: usize = 64;

/// Parses an XML document into [`Node`]s (comments, text and processing instructions dropped).
pub(super) fn parse_xml(text: &str, path: &Path) -> Result<Node> {
    let mut r = NsReader::from_str(text);
    r.config_mut().trim_text(true);
    let line_at = |pos: u64| {
        text.as_bytes()[..(pos as usize).min(text.len())].iter().filter(|&&b| b == b'\n').count() + 1
    };
    let mut stack: Vec<Node> = vec![Node::default()];
    loop {
        let pos = r.buffer_position();
        let (res, ev) = match r.read_resolved_event() {
            Ok(x) => x,
            Err(e) => {
                return Err(xml_err(path, format!("line {}: not well-formed XML: {e}", line_at(pos))));
            }
        };
        let ns = match res {
            ResolveResult::Bound(n) => String::from_utf8_lossy(n.as_ref()).into_owned(),
            _ => String::new(),
        };
        match ev {
            Event::Start(ref e) | Event::Empty(ref e) => {
                let mut node = Node {
                    ns,
                    name: String::from_utf8_lossy(e.local_name().as_ref()).into_owned(),
                    line: line_at(pos),
                    ..Default::default()
                };
                for a in e.attributes() {
                    let a = a.map_err(|e| xml_err(path, format!("line {}: {e}", node.line)))?;
                    let key = a.key;
                    if key.as_ref().starts_with(b"xmlns") {
                        continue;
                    }
                    let v = a
                        .unescape_value()
                        .map_err(|e| xml_err(path, format!("line {}: {e}", node.line)))?
                        .into_owned();
                    node.attrs.push((String::from_utf8_lossy(key.local_name().as_ref()).into_owned(), v));
                }
                if matches!(ev, Event::Empty(_)) {
                    if let Some(top) = stack.last_mut() {
                        top.children.push(node);
                    }
                } else {
                    if stack.len() > MAX_DEPTH {
                        return Err(xml_err(
                            path,
                            format!("line {}: elements nested deeper than {MAX_DEPTH}", node.line),
                        ));
                    }
                    stack.push(node);
                }
            }
            Event::End(_) => {
                let node = stack.pop().unwrap_or_default();
                match stack.last_mut() {
                    Some(top) => top.children.push(node),
                    None => return Err(xml_err(path, "unbalanced XML")),
                }
            }
            Event::Eof => break,
            _ => {}
        }
    }
    let mut doc = stack.pop().unwrap_or_default();
    if !stack.is_empty() {
        return Err(xml_err(path, "the XML ends inside an element"));
    }
    doc.children.pop().ok_or_else(|| xml_err(path, "no root element"))
}

/// Attribute `key` of `n` as an xs:double (INF, -INF and NaN too), if it is there.
pub(super) fn num_attr(n: &Node, key: &str, path: &Path) -> Result<Option<f64>> {
    match n.attr(key) {
        None => Ok(None),
        Some(v) => {
            let t = v.trim();
            let x = match t {
                "INF" => f64::INFINITY,
                "-INF" => f64::NEG_INFINITY,
                "NaN" => f64::NAN,
                _ => t.parse::<f64>().map_err(|_| {
                    xml_err(path, format!("line {}: <{}> `{key}` = `{v}` is not a number", n.line, n.name))
                })?,
            };
            Ok(Some(x))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_parser_resolves_namespaces_not_prefixes() {
        let xml = r#"<?xml version="1.0"?><!-- c --><a:Root xmlns:a="urn:x" xmlns="urn:y" k="1 &amp; 2"><b/><a:c/></a:Root>"#;
        let n = parse_xml(xml, Path::new("t.xml")).unwrap();
        assert!(n.is("urn:x", "Root"));
        assert_eq!(n.attr("k"), Some("1 & 2"));
        assert!(n.children[0].is("urn:y", "b") && n.children[1].is("urn:x", "c"));
        assert!(parse_xml("<a><b></a>", Path::new("t.xml")).is_err());
    }
}
