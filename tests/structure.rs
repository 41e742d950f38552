//! The shape of the source, checked (issue #39): no file in `src/` over 800 lines, no
//! function over 100, and no import circle between the modules of one folder (among
//! `src/`'s top-level modules, among `src/analysis/`'s files, …), read from the code's
//! `crate::` and `super::` paths with comments and strings removed.
//!
//! The limits are the project's: a file that grows past them holds two ideas, a
//! function past them two steps. Each scanner is tested on a synthetic case that it
//! must catch, so that a scanner that saw nothing would fail here.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const MAX_FILE_LINES: usize = 800;
const MAX_FN_LINES: usize = 100;

/// Every `.rs` file under `dir`, sorted.
fn sources(dir: &Path) -> Vec<PathBuf> {
    let mut out = vec![];
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// The text with comments removed and string and character literals emptied (their
/// newlines kept, so that line numbers stay), lifetimes left alone.
fn code_only(text: &str) -> String {
    let b: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    let blank = |out: &mut String, c: char| {
        if c == '\n' {
            out.push('\n')
        }
    };
    while i < b.len() {
        let c = b[i];
        let next = b.get(i + 1).copied();
        if c == '/' && next == Some('/') {
            while i < b.len() && b[i] != '\n' {
                i += 1;
            }
        } else if c == '/' && next == Some('*') {
            let mut depth = 0;
            while i < b.len() {
                if b[i] == '/' && b.get(i + 1) == Some(&'*') {
                    depth += 1;
                    i += 2;
                } else if b[i] == '*' && b.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    blank(&mut out, b[i]);
                    i += 1;
                }
            }
        } else if c == 'r' && (next == Some('"') || next == Some('#')) && !ident_before(&b, i) {
            // A raw string r"…" or r#"…"#.
            let mut j = i + 1;
            let mut hashes = 0;
            while b.get(j) == Some(&'#') {
                hashes += 1;
                j += 1;
            }
            if b.get(j) != Some(&'"') {
                out.push(c);
                i += 1;
                continue;
            }
            j += 1;
            loop {
                if j >= b.len() {
                    break;
                }
                if b[j] == '"' && (0..hashes).all(|k| b.get(j + 1 + k) == Some(&'#')) {
                    j += 1 + hashes;
                    break;
                }
                blank(&mut out, b[j]);
                j += 1;
            }
            out.push_str("\"\"");
            i = j;
        } else if c == '"' {
            i += 1;
            while i < b.len() && b[i] != '"' {
                if b[i] == '\\' {
                    blank(&mut out, b[i]);
                    i += 1;
                }
                if i < b.len() {
                    blank(&mut out, b[i]);
                }
                i += 1;
            }
            i += 1;
            out.push_str("\"\"");
        } else if c == '\'' {
            // A character literal ('x', '\n', '\u{7f}') or a lifetime ('a).
            let close = if next == Some('\\') {
                (i + 2..b.len().min(i + 12)).find(|&j| b[j] == '\'')
            } else if b.get(i + 2) == Some(&'\'') {
                Some(i + 2)
            } else {
                None
            };
            match close {
                Some(j) => {
                    out.push_str("' '");
                    i = j + 1;
                }
                None => {
                    out.push(c);
                    i += 1;
                }
            }
        } else {
            out.push(c);
            i += 1;
        }
    }
    out
}

fn ident_before(b: &[char], i: usize) -> bool {
    i > 0 && (b[i - 1].is_alphanumeric() || b[i - 1] == '_')
}

/// Each function's name, first line and length in lines (its `fn` line to its closing
/// brace), from code with comments and literals removed.
fn functions(code: &str) -> Vec<(String, usize, usize)> {
    let lines: Vec<&str> = code.lines().collect();
    let mut out = vec![];
    for (n, line) in lines.iter().enumerate() {
        let Some(name) = fn_name(line) else { continue };
        let mut depth = 0i64;
        let mut opened = false;
        'scan: for (m, l) in lines.iter().enumerate().skip(n) {
            let from = if m == n { line.find("fn ").unwrap() } else { 0 };
            for ch in l[from..].chars() {
                match ch {
                    '{' => {
                        depth += 1;
                        opened = true;
                    }
                    '}' => depth -= 1,
                    ';' if !opened && depth == 0 => break 'scan,
                    _ => {}
                }
                if opened && depth == 0 {
                    out.push((name.clone(), n + 1, m - n + 1));
                    break 'scan;
                }
            }
        }
    }
    out
}

fn fn_name(line: &str) -> Option<String> {
    let words: Vec<&str> = line.split_whitespace().collect();
    let k = words.iter().position(|w| *w == "fn")?;
    let before_ok = words[..k].iter().all(|w| {
        matches!(*w, "pub" | "const" | "unsafe" | "async" | "extern" | "\"\"")
            || w.starts_with("pub(")
            || w.starts_with("#[")
    });
    let name: String = words
        .get(k + 1)?
        .chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_')
        .collect();
    (before_ok && !name.is_empty()).then_some(name)
}

/// A file's module path under `src/` (`src/analysis/scale.rs` → `analysis::scale`,
/// `src/analysis/mod.rs` → `analysis`, `src/lib.rs` → the crate root, empty).
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap();
    let mut parts: Vec<String> = rel
        .iter()
        .map(|s| s.to_string_lossy().into_owned())
        .collect();
    let last = parts.pop().unwrap();
    let stem = last.trim_end_matches(".rs");
    if !matches!(stem, "mod" | "lib" | "main") {
        parts.push(stem.to_string());
    }
    parts
}

/// Every path the code names through `crate::` or `super::`, resolved to an absolute
/// path from the crate root (`use` groups `crate::{a, b::c}` expanded).
fn paths_named(code: &str, module: &[String]) -> Vec<Vec<String>> {
    let chars: Vec<char> = code.chars().collect();
    let mut out = vec![];
    let mut i = 0;
    while i < chars.len() {
        let rest: String = chars[i..chars.len().min(i + 7)].iter().collect();
        let start = if rest.starts_with("crate::") && !ident_before(&chars, i) {
            Some((vec![], i + 7))
        } else if rest.starts_with("super::") && !ident_before(&chars, i) {
            let mut base = module.to_vec();
            let mut j = i;
            while chars[j..].iter().collect::<String>().starts_with("super::") {
                base.pop();
                j += 7;
            }
            Some((base, j))
        } else {
            None
        };
        let Some((base, j)) = start else {
            i += 1;
            continue;
        };
        let (tree, end) = read_tree(&chars, j);
        for p in expand(&tree) {
            let mut full = base.clone();
            full.extend(p);
            out.push(full);
        }
        i = end.max(i + 1);
    }
    out
}

/// The code without its `#[cfg(test)]` items (a test may use any module).
fn without_tests(code: &str) -> String {
    let mut out = String::with_capacity(code.len());
    let mut rest = code;
    while let Some(k) = rest.find("#[cfg(test)]") {
        out.push_str(&rest[..k]);
        let item = &rest[k..];
        let (mut depth, mut end) = (0, item.len());
        for (j, ch) in item.char_indices() {
            match ch {
                '{' => depth += 1,
                '}' => {
                    depth -= 1;
                    if depth == 0 {
                        end = j + 1;
                        break;
                    }
                }
                ';' if depth == 0 => {
                    end = j + 1;
                    break;
                }
                _ => {}
            }
        }
        rest = &item[end..];
    }
    out.push_str(rest);
    out
}

/// A `use` tree: a path of segments, then either nothing or a braced group of trees.
#[derive(Debug)]
struct Tree {
    segments: Vec<String>,
    group: Vec<Tree>,
}

fn read_tree(c: &[char], mut i: usize) -> (Tree, usize) {
    let mut segments = vec![];
    let mut group = vec![];
    loop {
        while c.get(i).is_some_and(|x| x.is_whitespace()) {
            i += 1;
        }
        if c.get(i) == Some(&'{') {
            i += 1;
            loop {
                let (t, j) = read_tree(c, i);
                group.push(t);
                i = j;
                while c.get(i).is_some_and(|x| x.is_whitespace() || *x == ',') {
                    i += 1;
                }
                if c.get(i) == Some(&'}') || i >= c.len() {
                    i += 1;
                    break;
                }
            }
            break;
        }
        let s: String = c[i..]
            .iter()
            .take_while(|x| x.is_alphanumeric() || **x == '_')
            .collect();
        if s.is_empty() {
            break;
        }
        i += s.chars().count();
        segments.push(s);
        if c.get(i) == Some(&':') && c.get(i + 1) == Some(&':') {
            i += 2;
        } else {
            break;
        }
    }
    (Tree { segments, group }, i)
}

fn expand(t: &Tree) -> Vec<Vec<String>> {
    if t.group.is_empty() {
        return vec![t.segments.clone()];
    }
    let mut out = vec![];
    for g in &t.group {
        for mut p in expand(g) {
            let mut full = t.segments.clone();
            full.append(&mut p);
            out.push(full);
        }
    }
    out
}

/// The import edges between sibling modules: for a file in module `a` naming a path
/// `b`, the edge runs from `a`'s first component below their common parent to `b`'s,
/// where both are modules (`modules`); keyed by that parent.
type Edges = BTreeMap<Vec<String>, BTreeSet<(String, String)>>;

fn edges(src: &Path) -> Edges {
    let files = sources(src);
    let modules: BTreeSet<Vec<String>> = files.iter().map(|f| module_of(src, f)).collect();
    let mut out = Edges::new();
    for f in &files {
        let from = module_of(src, f);
        if from.first().is_some_and(|m| m == "bin") {
            continue;
        }
        let code = without_tests(&code_only(&std::fs::read_to_string(f).unwrap()));
        for to in paths_named(&code, &from) {
            let common = from.iter().zip(&to).take_while(|(a, b)| a == b).count();
            let (Some(a), Some(b)) = (from.get(common), to.get(common)) else {
                continue;
            };
            let target: Vec<String> = to[..=common].to_vec();
            if modules.contains(&target) {
                out.entry(from[..common].to_vec())
                    .or_default()
                    .insert((a.clone(), b.clone()));
            }
        }
    }
    out
}

/// The circles of a directed graph: its strongly connected components of more than one
/// node (each sorted; the components in order), or a node that names itself.
fn circles(edges: &BTreeSet<(String, String)>) -> Vec<Vec<String>> {
    let mut next: BTreeMap<&str, BTreeSet<&str>> = BTreeMap::new();
    for (a, b) in edges {
        next.entry(a).or_default().insert(b);
        next.entry(b).or_default();
    }
    let reach = |from: &str| {
        let mut seen = BTreeSet::new();
        let mut stack = vec![from];
        while let Some(n) = stack.pop() {
            for m in &next[n] {
                if seen.insert(*m) {
                    stack.push(m);
                }
            }
        }
        seen
    };
    let reached: BTreeMap<&str, BTreeSet<&str>> = next.keys().map(|n| (*n, reach(n))).collect();
    let mut out: Vec<Vec<String>> = vec![];
    for (n, r) in &reached {
        if !r.contains(n) {
            continue;
        }
        let c: Vec<String> = r
            .iter()
            .filter(|m| reached[**m].contains(n))
            .map(|m| m.to_string())
            .collect();
        if !out.contains(&c) {
            out.push(c);
        }
    }
    out
}

#[test]
fn no_file_over_the_limit() {
    let long: Vec<String> = sources(Path::new("src"))
        .iter()
        .filter_map(|f| {
            let n = std::fs::read_to_string(f).unwrap().lines().count();
            (n > MAX_FILE_LINES).then(|| format!("{}: {n} lines", f.display()))
        })
        .collect();
    assert!(
        long.is_empty(),
        "files over {MAX_FILE_LINES} lines (split each by its ideas):\n{}",
        long.join("\n")
    );
}

#[test]
fn no_function_over_the_limit() {
    let mut long = vec![];
    for f in sources(Path::new("src")) {
        let code = code_only(&std::fs::read_to_string(&f).unwrap());
        for (name, line, n) in functions(&code) {
            if n > MAX_FN_LINES {
                long.push(format!("{}:{line}: fn {name}: {n} lines", f.display()));
            }
        }
    }
    assert!(
        long.is_empty(),
        "functions over {MAX_FN_LINES} lines:\n{}",
        long.join("\n")
    );
}

#[test]
fn no_import_circle() {
    let mut found = vec![];
    for (parent, e) in edges(Path::new("src")) {
        for c in circles(&e) {
            let at = if parent.is_empty() {
                "crate".to_string()
            } else {
                parent.join("::")
            };
            let why: Vec<String> = e
                .iter()
                .filter(|(a, b)| c.contains(a) && c.contains(b))
                .map(|(a, b)| format!("{a} → {b}"))
                .collect();
            found.push(format!("in {at}: {} ({})", c.join(", "), why.join(", ")));
        }
    }
    assert!(found.is_empty(), "import circles:\n{}", found.join("\n"));
}

/// The scanners on cases they must catch: a function of 103 lines hidden behind braces
/// in strings, comments and character literals; a circle through a `use` group and a
/// `super::` path; and none through a test module.
#[test]
fn the_scanners_catch_what_they_look_for() {
    let mut text = String::from("/// doc {\npub fn long(x: &'static str) -> char {\n");
    for _ in 0..100 {
        text.push_str("    let _ = \"}\"; // }\n");
    }
    text.push_str("    '}'\n}\nfn short() {}\n");
    let found = functions(&code_only(&text));
    assert_eq!(
        found,
        vec![("long".to_string(), 2, 103), ("short".to_string(), 105, 1)]
    );
    assert_eq!(
        code_only("let s = r#\"{ \" }\"#; let c = '\\u{7b}'; 'a: loop {}"),
        "let s = \"\"; let c = ' '; 'a: loop {}"
    );

    let dir = std::env::temp_dir().join(format!("silo-structure-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("analysis")).unwrap();
    std::fs::write(
        dir.join("lib.rs"),
        "pub mod analysis;\npub mod pour;\npub mod runner;\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("runner.rs"),
        "use crate::{analysis::jams::x, protocol};\n#[cfg(test)]\nmod tests {\n    use crate::pour;\n}\n",
    )
    .unwrap();
    std::fs::write(dir.join("pour.rs"), "use crate::runner::Queue;\n").unwrap();
    std::fs::write(
        dir.join("analysis/mod.rs"),
        "pub mod jams;\npub mod scale;\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("analysis/jams.rs"),
        "fn f() { super::scale::g() }\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("analysis/scale.rs"),
        "use crate::runner::Record; // crate::nothing\nuse crate::analysis::jams;\n",
    )
    .unwrap();
    let e = edges(&dir);
    std::fs::remove_dir_all(&dir).unwrap();
    let at = |p: &[&str]| e.get(&p.iter().map(|s| s.to_string()).collect::<Vec<_>>());
    assert_eq!(
        circles(at(&["analysis"]).unwrap()),
        vec![vec!["jams".to_string(), "scale".to_string()]]
    );
    assert_eq!(
        circles(at(&[]).unwrap()),
        vec![vec!["analysis".to_string(), "runner".to_string()]]
    );
}
