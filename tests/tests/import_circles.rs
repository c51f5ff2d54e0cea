//! No import circles between the project's source files (issue 31): no file may import a file
//! that imports it back, directly or through others.
//!
//! What counts as an import: a path that names another module of the same crate, in a `use`
//! or inline (`crate::a::b`, `super::x`, `self::child`, or a child module by its bare name),
//! resolved to the deepest module that has a file (an item the crate root re-exports, to the
//! module that defines it; a path inside an inline `mod tests { … }` from that module, so its
//! `super` is the file's module). `mod x;` declarations are not imports, and
//! neither are comments or strings (doc links included). A module and the modules nested in it
//! are one unit: a submodule naming its parent's items (`use super::Integrator` in
//! `integrator/events.rs`, whose `impl` blocks extend the parent's type) is not a circle with the
//! parent naming the submodule's. Every crate root of the workspace is read: each `lib.rs`,
//! `main.rs` and `src/bin/*.rs`, with the modules it declares. Cross-crate paths cannot close a
//! circle (Cargo refuses cyclic crates), so they are not followed.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use system_tests::root;

/// A module path inside one crate (`[]` is the root).
type ModPath = Vec<String>;

/// The files of one crate, by module path, as its root's `mod` declarations reach them.
struct Crate {
    files: BTreeMap<ModPath, PathBuf>,
    /// Items the root re-exports, by name, with the module that defines each.
    reexports: BTreeMap<String, ModPath>,
}

/// Source text with comments, string and character literals blanked out (newlines kept).
fn code_only(src: &str) -> String {
    let b = src.as_bytes();
    let mut out = String::with_capacity(src.len());
    let mut i = 0;
    let blank = |out: &mut String, s: &[u8]| {
        for &c in s {
            out.push(if c == b'\n' { '\n' } else { ' ' });
        }
    };
    while i < b.len() {
        let rest = &b[i..];
        if rest.starts_with(b"//") {
            let end = rest.iter().position(|&c| c == b'\n').unwrap_or(rest.len());
            blank(&mut out, &rest[..end]);
            i += end;
        } else if rest.starts_with(b"/*") {
            // Nested block comments, as Rust has them.
            let (mut depth, mut j) = (0usize, 0usize);
            while j < rest.len() {
                if rest[j..].starts_with(b"/*") {
                    depth += 1;
                    j += 2;
                } else if rest[j..].starts_with(b"*/") {
                    depth -= 1;
                    j += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    j += 1;
                }
            }
            blank(&mut out, &rest[..j]);
            i += j;
        } else if let Some(len) = raw_string_len(rest) {
            blank(&mut out, &rest[..len]);
            i += len;
        } else if rest[0] == b'"' {
            let mut j = 1;
            while j < rest.len() && rest[j] != b'"' {
                j += if rest[j] == b'\\' { 2 } else { 1 };
            }
            let len = (j + 1).min(rest.len());
            blank(&mut out, &rest[..len]);
            i += len;
        } else if let Some(len) = (rest[0] == b'\'').then(|| char_literal_len(&src[i..])).flatten() {
            blank(&mut out, &rest[..len]);
            i += len;
        } else {
            // Whole UTF-8 characters: the text is valid UTF-8 and literals were cut on ASCII.
            let c = src[i..].chars().next().unwrap_or(' ');
            out.push(c);
            i += c.len_utf8();
        }
    }
    out
}

/// Length of a raw string literal `r"…"`, `r#"…"#`, `br"…"` at the start of `s`.
fn raw_string_len(s: &[u8]) -> Option<usize> {
    let start = if s.starts_with(b"br") {
        2
    } else if s.starts_with(b"r") {
        1
    } else {
        return None;
    };
    let hashes = s[start..].iter().take_while(|&&c| c == b'#').count();
    if s.get(start + hashes) != Some(&b'"') {
        return None;
    }
    let mut close = vec![b'"'];
    close.extend(std::iter::repeat_n(b'#', hashes));
    let body = start + hashes + 1;
    let end = s[body..].windows(close.len()).position(|w| w == close.as_slice())?;
    Some(body + end + close.len())
}

/// Length of a character literal at the start of `s` (`'a'`, `'\n'`, `'\u{1F600}'`), None for a
/// lifetime or label (`'a`, `'static`).
fn char_literal_len(s: &str) -> Option<usize> {
    let mut chars = s.char_indices().skip(1);
    match chars.next()? {
        (_, '\\') => s.get(3..)?.find('\'').map(|end| end + 4),
        (_, c) => chars.next().filter(|&(_, q)| q == '\'').map(|(j, _)| j + 1).filter(|_| c != '\''),
    }
}

/// The tokens of code: identifiers, `::`, and single punctuation characters.
fn tokens(code: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut chars = code.char_indices().peekable();
    while let Some((i, c)) = chars.next() {
        if c.is_alphanumeric() || c == '_' {
            let mut end = i + c.len_utf8();
            while let Some(&(j, d)) = chars.peek() {
                if d.is_alphanumeric() || d == '_' {
                    end = j + d.len_utf8();
                    chars.next();
                } else {
                    break;
                }
            }
            out.push(code[i..end].to_string());
        } else if c == ':' && chars.peek().map(|&(_, d)| d) == Some(':') {
            chars.next();
            out.push("::".into());
        } else if !c.is_whitespace() {
            out.push(c.to_string());
        }
    }
    out
}

/// Every path starting at token `i` (an identifier), use-tree groups expanded: `a::{b, c::d}`
/// gives `a::b` and `a::c::d`. Returns the paths and the index after them.
fn paths_at(t: &[String], i: usize) -> (Vec<Vec<String>>, usize) {
    let mut prefix = vec![t[i].clone()];
    let mut j = i + 1;
    while j + 1 < t.len() && t[j] == "::" {
        if t[j + 1] == "{" {
            let (mut all, mut k) = (Vec::new(), j + 2);
            while k < t.len() && t[k] != "}" {
                if t[k] == "," {
                    k += 1;
                    continue;
                }
                if is_ident(&t[k]) {
                    let (inner, next) = paths_at(t, k);
                    all.extend(inner.into_iter().map(|p| [prefix.clone(), p].concat()));
                    k = next;
                } else {
                    k += 1;
                }
            }
            if all.is_empty() {
                all.push(prefix);
            }
            return (all, k + 1);
        }
        if !is_ident(&t[j + 1]) {
            break;
        }
        prefix.push(t[j + 1].clone());
        j += 2;
    }
    (vec![prefix], j)
}

fn is_ident(s: &str) -> bool {
    s.chars().next().is_some_and(|c| c.is_alphabetic() || c == '_')
}

/// The `mod name;` declarations of a file (not inline `mod name { … }`).
fn declared_modules(t: &[String]) -> Vec<String> {
    (0..t.len().saturating_sub(2))
        .filter(|&i| t[i] == "mod" && is_ident(&t[i + 1]) && t[i + 2] == ";")
        .map(|i| t[i + 1].clone())
        .collect()
}

/// The file of child module `name` of the module in `file` (a root or `mod.rs` owns its folder;
/// `a.rs` owns `a/`).
fn child_file(file: &Path, name: &str) -> Option<PathBuf> {
    let dir = file.parent()?;
    let stem = file.file_stem()?.to_str()?;
    // A binary under src/bin/ declares its modules in src/bin/<name>/.
    let bin_root = dir.ends_with("src/bin");
    let base =
        if !bin_root && ["lib", "main", "mod"].contains(&stem) { dir.to_path_buf() } else { dir.join(stem) };
    [base.join(format!("{name}.rs")), base.join(name).join("mod.rs")].into_iter().find(|p| p.is_file())
}

/// The crate rooted at `root_file`, following its `mod` declarations, with the root's re-exports.
fn read_crate(root_file: &Path) -> Crate {
    let mut files = BTreeMap::new();
    let mut todo = vec![(ModPath::new(), root_file.to_path_buf())];
    while let Some((path, file)) = todo.pop() {
        let src = std::fs::read_to_string(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        for name in declared_modules(&tokens(&code_only(&src))) {
            if let Some(child) = child_file(&file, &name) {
                todo.push(([path.clone(), vec![name]].concat(), child));
            }
        }
        files.insert(path, file);
    }
    let mut krate = Crate { files, reexports: BTreeMap::new() };
    krate.reexports = root_reexports(&krate, root_file);
    krate
}

/// The items the crate root re-exports (`pub use metrics::{Layout, Metrics}`), each with the
/// module that defines it: `crate::Metrics` then imports `metrics`, not the root.
fn root_reexports(krate: &Crate, root_file: &Path) -> BTreeMap<String, ModPath> {
    let src = std::fs::read_to_string(root_file).unwrap_or_else(|e| panic!("{}: {e}", root_file.display()));
    let t = tokens(&code_only(&src));
    let children = declared_modules(&t);
    let mut out = BTreeMap::new();
    for i in 0..t.len().saturating_sub(1) {
        // `pub use`, `pub(crate) use`.
        let public = t[i] == "pub"
            && (t[i + 1] == "use" || t.get(i + 5).is_some_and(|s| s == "use") && t[i + 1] == "(");
        if !public {
            continue;
        }
        let at = if t[i + 1] == "use" { i + 2 } else { i + 6 };
        if !t.get(at).is_some_and(|s| is_ident(s)) {
            continue;
        }
        for p in paths_at(&t, at).0 {
            let (Some(name), Some(module)) = (p.last(), resolve(krate, &Vec::new(), &children, &p)) else {
                continue;
            };
            if !module.is_empty() {
                out.insert(name.clone(), module);
            }
        }
    }
    out
}

/// The module files `file` (module `at` of `krate`) imports. Inside an inline `mod name { … }`
/// (a `tests` module) paths are read from that module: its `super` is the file's module.
fn imports(krate: &Crate, at: &ModPath, file: &Path) -> BTreeSet<ModPath> {
    let src = std::fs::read_to_string(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    let t = tokens(&code_only(&src));
    let children = declared_modules(&t);
    let mut out = BTreeSet::new();
    // The inline modules around token i: (name, the brace depth outside it).
    let (mut inline, mut depth): (Vec<(String, usize)>, usize) = (Vec::new(), 0);
    let mut i = 0;
    while i < t.len() {
        match t[i].as_str() {
            "mod"
                if is_ident(t.get(i + 1).map_or("", String::as_str))
                    && t.get(i + 2).is_some_and(|s| s == "{") =>
            {
                inline.push((t[i + 1].clone(), depth));
                depth += 1;
                i += 3;
                continue;
            }
            "{" => depth += 1,
            "}" => {
                depth = depth.saturating_sub(1);
                if inline.last().is_some_and(|&(_, d)| d == depth) {
                    inline.pop();
                }
            }
            _ => {}
        }
        let starts_path =
            is_ident(&t[i]) && (i == 0 || t[i - 1] != "::") && t.get(i + 1).is_some_and(|s| s == "::");
        if !starts_path {
            i += 1;
            continue;
        }
        let here: ModPath = at.iter().cloned().chain(inline.iter().map(|(n, _)| n.clone())).collect();
        let top = if inline.is_empty() { children.as_slice() } else { &[] };
        let (paths, next) = paths_at(&t, i);
        for p in paths {
            if let Some(target) = resolve(krate, &here, top, &p) {
                out.insert(target);
            }
        }
        i = next;
    }
    out.remove(at);
    out
}

/// The deepest module with a file that path `p`, written in module `at`, names (through the
/// crate root's `pub use` to the module that defines the item); None for paths into other
/// crates or std.
fn resolve(krate: &Crate, at: &ModPath, children: &[String], p: &[String]) -> Option<ModPath> {
    let (mut abs, rest): (ModPath, &[String]) = match p[0].as_str() {
        "crate" => (Vec::new(), &p[1..]),
        "self" => (at.clone(), &p[1..]),
        "super" => {
            let ups = p.iter().take_while(|s| *s == "super").count();
            (at[..at.len().checked_sub(ups)?].to_vec(), &p[ups..])
        }
        name if children.iter().any(|c| c == name) => (at.clone(), p),
        _ => return None,
    };
    for seg in rest {
        let mut next = abs.clone();
        next.push(seg.clone());
        if !krate.files.contains_key(&next) {
            if abs.is_empty() {
                if let Some(m) = krate.reexports.get(seg) {
                    return Some(m.clone());
                }
            }
            break;
        }
        abs = next;
    }
    Some(abs)
}

/// Whether one module is the other or nested in it.
fn nested(a: &ModPath, b: &ModPath) -> bool {
    a.starts_with(b) || b.starts_with(a)
}

/// Import edges between files of one crate, with the unit rule applied.
fn edges(krate: &Crate) -> BTreeMap<ModPath, BTreeSet<ModPath>> {
    krate
        .files
        .iter()
        .map(|(at, file)| {
            (at.clone(), imports(krate, at, file).into_iter().filter(|to| !nested(at, to)).collect())
        })
        .collect()
}

/// The strongly connected components with more than one file (Tarjan).
fn circles(g: &BTreeMap<ModPath, BTreeSet<ModPath>>) -> Vec<Vec<ModPath>> {
    struct State<'a> {
        g: &'a BTreeMap<ModPath, BTreeSet<ModPath>>,
        index: BTreeMap<&'a ModPath, usize>,
        low: BTreeMap<&'a ModPath, usize>,
        stack: Vec<&'a ModPath>,
        on: BTreeSet<&'a ModPath>,
        out: Vec<Vec<ModPath>>,
    }
    fn visit<'a>(s: &mut State<'a>, v: &'a ModPath) {
        let n = s.index.len();
        s.index.insert(v, n);
        s.low.insert(v, n);
        s.stack.push(v);
        s.on.insert(v);
        for w in s.g.get(v).into_iter().flatten() {
            let Some((w, _)) = s.g.get_key_value(w) else { continue };
            if !s.index.contains_key(w) {
                visit(s, w);
                let lw = s.low[w];
                let lv = s.low.get_mut(v).expect("visited");
                *lv = (*lv).min(lw);
            } else if s.on.contains(w) {
                let iw = s.index[w];
                let lv = s.low.get_mut(v).expect("visited");
                *lv = (*lv).min(iw);
            }
        }
        if s.low[v] == s.index[v] {
            let mut scc = Vec::new();
            while let Some(w) = s.stack.pop() {
                s.on.remove(w);
                scc.push(w.clone());
                if w == v {
                    break;
                }
            }
            if scc.len() > 1 {
                s.out.push(scc);
            }
        }
    }
    let mut s = State {
        g,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on: BTreeSet::new(),
        out: Vec::new(),
    };
    for v in g.keys() {
        if !s.index.contains_key(v) {
            visit(&mut s, v);
        }
    }
    s.out
}

/// Every crate root of the workspace's own crates.
fn crate_roots() -> Vec<PathBuf> {
    let mut roots = Vec::new();
    for entry in std::fs::read_dir(root()).expect("the workspace root").flatten() {
        let src = entry.path().join("src");
        if !entry.path().join("Cargo.toml").is_file() || !src.is_dir() {
            continue;
        }
        roots.extend(["lib.rs", "main.rs"].iter().map(|f| src.join(f)).filter(|p| p.is_file()));
        if let Ok(bins) = std::fs::read_dir(src.join("bin")) {
            roots.extend(
                bins.flatten().map(|e| e.path()).filter(|p| p.extension().is_some_and(|x| x == "rs")),
            );
        }
    }
    roots.sort();
    roots
}

/// A readable account of each circle: its files and the imports that tie them.
fn describe(krate: &Crate, g: &BTreeMap<ModPath, BTreeSet<ModPath>>, scc: &[ModPath]) -> String {
    let name =
        |m: &ModPath| krate.files[m].strip_prefix(root()).unwrap_or(&krate.files[m]).display().to_string();
    let mut lines = Vec::new();
    for a in scc {
        for b in g[a].iter().filter(|b| scc.contains(b)) {
            lines.push(format!("  {} -> {}", name(a), name(b)));
        }
    }
    lines.join("\n")
}

#[test]
fn no_file_imports_a_file_that_imports_it_back() {
    let roots = crate_roots();
    assert!(roots.len() >= 10, "found only {} crate roots under {}", roots.len(), root().display());
    let mut found = Vec::new();
    let mut files = 0;
    for r in &roots {
        let krate = read_crate(r);
        files += krate.files.len();
        let g = edges(&krate);
        for scc in circles(&g) {
            found.push(describe(&krate, &g, &scc));
        }
    }
    // The walk must reach the nested modules, or the check would pass vacuously.
    assert!(files > 100, "read only {files} files");
    assert!(found.is_empty(), "{} import circle(s):\n{}", found.len(), found.join("\n\n"));
}

/// The checker itself: a circle through three files, a submodule that names its parent, and the
/// path forms it must read.
#[test]
fn the_checker_finds_a_circle_and_only_circles() {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let src = dir.path();
    let write = |rel: &str, text: &str| {
        let p = src.join(rel);
        std::fs::create_dir_all(p.parent().expect("a parent")).expect("a folder");
        std::fs::write(p, text).expect("a file");
    };
    write("lib.rs", "mod a;\nmod b;\nmod c;\nmod p;\nmod r;\nmod s;\npub use s::S;\n");
    // s's tests reach r through `super::super` (the inline module's parent is s, its parent the
    // root), and r names the root's re-export of s's item: a circle r <-> s.
    write("r.rs", "pub struct R;\nfn f() -> crate::S { todo() }\n");
    write("s.rs", "pub struct S;\n#[cfg(test)]\nmod tests {\n    use super::super::r::R;\n}\n");
    // a -> b (grouped use), b -> c (inline path), c -> a (super from a nested module's view: c is
    // a sibling, so `crate::a`); p/q.rs names its parent, which names it: one unit.
    write("a.rs", "use crate::{b::{Thing, Other}};\n// crate::p::X in a comment\n");
    write("b.rs", "fn f() { let s = \"crate::p\"; crate::c::g(); }\n");
    write("c.rs", "pub fn g() { super::a::h(); let c = '\"'; }\n");
    write("p/mod.rs", "mod q;\nuse q::Q;\npub struct P;\n");
    write("p/q.rs", "use super::P;\npub struct Q;\n");
    let krate = read_crate(&src.join("lib.rs"));
    assert_eq!(krate.files.len(), 8, "{:?}", krate.files.keys().collect::<Vec<_>>());
    let g = edges(&krate);
    let m = |s: &str| s.split('/').filter(|x| !x.is_empty()).map(String::from).collect::<ModPath>();
    assert_eq!(g[&m("a")], BTreeSet::from([m("b")]), "a comment is not an import");
    assert_eq!(g[&m("b")], BTreeSet::from([m("c")]), "a string is not an import");
    assert_eq!(g[&m("c")], BTreeSet::from([m("a")]));
    assert!(g[&m("p")].is_empty() && g[&m("p/q")].is_empty(), "a module and its submodule are one unit");
    assert_eq!(g[&m("r")], BTreeSet::from([m("s")]), "a root re-export leads to its module");
    assert_eq!(g[&m("s")], BTreeSet::from([m("r")]), "super inside an inline module");
    let found: BTreeSet<BTreeSet<ModPath>> =
        circles(&g).into_iter().map(|c| c.into_iter().collect()).collect();
    assert_eq!(
        found,
        BTreeSet::from([BTreeSet::from([m("a"), m("b"), m("c")]), BTreeSet::from([m("r"), m("s")])]),
    );
}
