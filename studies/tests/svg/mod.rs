//! Reading the plots' SVG back in tests (the integration tests, and the unit tests of
//! `studies::plots` through `#[path]`): elements with their attributes, texts with their
//! positions, and the layout checks every plot must pass.
#![allow(dead_code)]

use std::path::Path;

/// The outline of a plot area and of a legend box (`studies::legend::{FRAME, LEGEND_BORDER}`).
pub const FRAME: &str = "#5A5A5A";
pub const LEGEND_BORDER: &str = "#AAAAAA";

/// An SVG's elements (name and attributes) and texts (with the position of their element);
/// panics unless it is well-formed XML whose root is `svg`.
pub struct Svg {
    pub elems: Vec<(String, Vec<(String, String)>)>,
    pub texts: Vec<String>,
    /// Each text with its element's x and y.
    pub placed: Vec<(String, f64, f64)>,
}

/// A rectangle: left, top, right, bottom, px.
pub type Rect = [f64; 4];

impl Svg {
    pub fn read(path: &Path) -> Svg {
        use quick_xml::events::Event;
        let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let mut rd = quick_xml::Reader::from_str(&text);
        let (mut elems, mut texts, mut placed) = (Vec::new(), Vec::new(), Vec::new());
        let mut depth = 0i32;
        let attrs = |e: &quick_xml::events::BytesStart| {
            e.attributes()
                .map(|a| {
                    let a = a.unwrap();
                    (
                        String::from_utf8_lossy(a.key.as_ref()).into_owned(),
                        a.unescape_value().unwrap().into_owned(),
                    )
                })
                .collect::<Vec<_>>()
        };
        let mut at = (f64::NAN, f64::NAN);
        loop {
            match rd.read_event().unwrap_or_else(|e| panic!("{}: {e}", path.display())) {
                Event::Start(e) => {
                    depth += 1;
                    let a = attrs(&e);
                    let num = |k: &str| {
                        a.iter().find(|(n, _)| n == k).map_or(f64::NAN, |v| v.1.parse().unwrap_or(f64::NAN))
                    };
                    at = (num("x"), num("y"));
                    elems.push((String::from_utf8_lossy(e.name().as_ref()).into_owned(), a));
                }
                Event::Empty(e) => {
                    elems.push((String::from_utf8_lossy(e.name().as_ref()).into_owned(), attrs(&e)))
                }
                Event::End(_) => depth -= 1,
                Event::Text(t) => {
                    let s = t.unescape().unwrap().into_owned();
                    if !s.trim().is_empty() {
                        placed.push((s.trim().to_string(), at.0, at.1));
                    }
                    texts.push(s);
                }
                Event::Eof => break,
                _ => {}
            }
        }
        assert_eq!(depth, 0, "unbalanced tags in {}", path.display());
        assert_eq!(elems.first().map(|e| e.0.as_str()), Some("svg"), "{}", path.display());
        Svg { elems, texts, placed }
    }

    pub fn count(&self, name: &str) -> usize {
        self.elems.iter().filter(|e| e.0 == name).count()
    }

    /// Elements `name` whose attribute `attr` is `value`.
    pub fn count_with(&self, name: &str, attr: &str, value: &str) -> usize {
        self.with(name, attr, value).count()
    }

    pub fn with<'a>(
        &'a self,
        name: &'a str,
        attr: &'a str,
        value: &'a str,
    ) -> impl Iterator<Item = &'a [(String, String)]> + 'a {
        self.elems
            .iter()
            .filter(move |e| e.0 == name && e.1.iter().any(|(k, v)| k == attr && v == value))
            .map(|e| &e.1[..])
    }

    /// The data curves (polylines 2 px wide with more than two vertices; axes, ticks, legend
    /// keys and marker strokes are 1 px wide or two-vertex lines): their vertex counts.
    pub fn curves(&self) -> Vec<usize> {
        self.elems
            .iter()
            .filter(|e| e.0 == "polyline" && attr(&e.1, "stroke-width") == Some("2"))
            .map(|e| attr(&e.1, "points").map_or(0, |p| p.split_whitespace().count()))
            .filter(|n| *n > 2)
            .collect()
    }

    pub fn has(&self, s: &str) -> bool {
        self.texts.iter().any(|t| t.contains(s))
    }

    /// Panics unless every text of `wanted` is in the SVG.
    pub fn assert_has<'a>(&self, wanted: impl IntoIterator<Item = &'a str>) {
        for s in wanted {
            assert!(self.has(s), "no `{s}` in {:?}", self.texts);
        }
    }

    /// The rectangles outlined in `stroke`.
    pub fn outlined(&self, stroke: &str) -> Vec<Rect> {
        self.with("rect", "stroke", stroke)
            .map(|a| {
                let n = |k: &str| attr(a, k).and_then(|v| v.parse::<f64>().ok()).unwrap();
                [n("x"), n("y"), n("x") + n("width"), n("y") + n("height")]
            })
            .collect()
    }

    /// Centres of the markers of `fill`: circles, squares (rects) and polygons of that colour.
    pub fn markers(&self, name: &str, fill: &str) -> Vec<(f64, f64)> {
        self.with(name, "fill", fill)
            .filter_map(|a| {
                let n = |k: &str| attr(a, k).and_then(|v| v.parse::<f64>().ok());
                match name {
                    "circle" => Some((n("cx")?, n("cy")?)),
                    "rect" => Some((n("x")? + n("width")? / 2.0, n("y")? + n("height")? / 2.0)),
                    _ => {
                        let pts: Vec<(f64, f64)> = attr(a, "points")?
                            .split_whitespace()
                            .filter_map(|p| p.split_once(','))
                            .map(|(x, y)| (x.parse().unwrap(), y.parse().unwrap()))
                            .collect();
                        let k = pts.len() as f64;
                        Some((
                            pts.iter().map(|p| p.0).sum::<f64>() / k,
                            pts.iter().map(|p| p.1).sum::<f64>() / k,
                        ))
                    }
                }
            })
            .collect()
    }

    /// Panics unless the SVG has one legend box, clear of every plot area, and each of `keys`
    /// is a text inside that box.
    pub fn assert_legend_outside(&self, keys: &[&str]) {
        let legends = self.outlined(LEGEND_BORDER);
        assert_eq!(legends.len(), 1, "one legend box: {legends:?}");
        let frames = self.outlined(FRAME);
        assert!(!frames.is_empty(), "no plot area outlined");
        let l = legends[0];
        for f in &frames {
            assert!(!overlaps(f, &l), "the legend {l:?} overlaps the plot area {f:?}");
        }
        for k in keys {
            // The text itself, else one that holds it (a tick label may be the same number).
            let (_, x, y) = self
                .placed
                .iter()
                .find(|(t, _, _)| t == k)
                .or_else(|| self.placed.iter().find(|(t, _, _)| t.contains(k)))
                .unwrap_or_else(|| panic!("no text `{k}` in {:?}", self.placed));
            assert!(
                l[0] <= *x && *x <= l[2] && l[1] <= *y && *y <= l[3],
                "`{k}` at ({x}, {y}) is not in the legend {l:?}"
            );
        }
    }
}

fn attr<'a>(a: &'a [(String, String)], k: &str) -> Option<&'a str> {
    a.iter().find(|(n, _)| n == k).map(|(_, v)| v.as_str())
}

/// Whether two rectangles share any area.
pub fn overlaps(a: &Rect, b: &Rect) -> bool {
    a[0] < b[2] && b[0] < a[2] && a[1] < b[3] && b[1] < a[3]
}

/// The smallest distance between a point of `a` and one of `b`.
pub fn nearest(a: &[(f64, f64)], b: &[(f64, f64)]) -> f64 {
    a.iter().flat_map(|p| b.iter().map(move |q| (p.0 - q.0).hypot(p.1 - q.1))).fold(f64::INFINITY, f64::min)
}
