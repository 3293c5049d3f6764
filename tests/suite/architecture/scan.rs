//! Reading Rust source for the architecture tests: a tokenizer that drops
//! comments and literals (keeping line numbers), the module paths that `use`
//! items and `crate::`/`super::`/`self::` paths name, and function spans.
//!
//! It is a reader of this repository's code, not a Rust parser: it knows
//! files and folders as modules (`a.rs`, `a/mod.rs`, `a/b.rs`), inline
//! `mod x { .. }` blocks, `use` trees with groups, globs and `as`, and
//! re-exports (`pub use child::Name`, `pub use child::*`) so that a path
//! through a re-export is charged to the module that defines the item.

use std::collections::{BTreeMap, BTreeSet};

/// A token: an identifier (keywords included), `::`, or one punctuation character.
#[derive(Debug, Clone, PartialEq)]
pub enum Tok {
    Ident(String),
    PathSep,
    Punct(char),
}

/// A token and the 1-based line it starts on.
#[derive(Debug, Clone)]
pub struct Token {
    pub tok: Tok,
    pub line: usize,
}

/// The tokens of `text`: comments, string, char and number literals dropped.
pub fn tokens(text: &str) -> Vec<Token> {
    let c: Vec<char> = text.chars().collect();
    let n = c.len();
    let mut out = Vec::new();
    let (mut i, mut line) = (0, 1);
    // Skip from i to just past `end` (a char), counting lines; escapes skipped when `escapes`.
    let skip_to = |i: &mut usize, line: &mut usize, end: &[char], escapes: bool| {
        while *i < n {
            if escapes && c[*i] == '\\' {
                if c.get(*i + 1) == Some(&'\n') {
                    *line += 1;
                }
                *i += 2;
                continue;
            }
            if c[*i..].starts_with(end) {
                *i += end.len();
                return;
            }
            if c[*i] == '\n' {
                *line += 1;
            }
            *i += 1;
        }
    };
    while i < n {
        let ch = c[i];
        if ch == '\n' {
            line += 1;
            i += 1;
        } else if ch.is_whitespace() {
            i += 1;
        } else if c[i..].starts_with(&['/', '/']) {
            while i < n && c[i] != '\n' {
                i += 1;
            }
        } else if c[i..].starts_with(&['/', '*']) {
            let mut depth = 0;
            while i < n {
                if c[i..].starts_with(&['/', '*']) {
                    depth += 1;
                    i += 2;
                } else if c[i..].starts_with(&['*', '/']) {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    if c[i] == '\n' {
                        line += 1;
                    }
                    i += 1;
                }
            }
        } else if let Some(hashes) = raw_string_start(&c, i) {
            // r"..", r#".."#, br#".."#: no escapes, ends at a quote and the same hashes.
            let open = c[i..].iter().position(|&x| x == '"').unwrap();
            i += open + 1;
            let mut end = vec!['"'];
            end.extend(std::iter::repeat_n('#', hashes));
            skip_to(&mut i, &mut line, &end, false);
        } else if ch == '"' || (ch == 'b' && c.get(i + 1) == Some(&'"')) {
            i += if ch == 'b' { 2 } else { 1 };
            skip_to(&mut i, &mut line, &['"'], true);
        } else if ch == '\'' || (ch == 'b' && c.get(i + 1) == Some(&'\'')) {
            let q = if ch == 'b' { i + 1 } else { i };
            if c.get(q + 1) == Some(&'\\') {
                i = q + 1;
                skip_to(&mut i, &mut line, &['\''], true);
            } else if c.get(q + 2) == Some(&'\'') {
                i = q + 3;
            } else {
                // A lifetime or a label: the quote alone; the name follows as an identifier.
                out.push(Token {
                    tok: Tok::Punct('\''),
                    line,
                });
                i = q + 1;
            }
        } else if ch.is_ascii_digit() {
            while i < n && (c[i].is_alphanumeric() || c[i] == '_') {
                i += 1;
            }
        } else if ch.is_alphabetic() || ch == '_' {
            let start = i;
            while i < n && (c[i].is_alphanumeric() || c[i] == '_') {
                i += 1;
            }
            let mut word: String = c[start..i].iter().collect();
            if word == "r" && c.get(i) == Some(&'#') {
                // A raw identifier r#name.
                let s2 = i + 1;
                i = s2;
                while i < n && (c[i].is_alphanumeric() || c[i] == '_') {
                    i += 1;
                }
                word = c[s2..i].iter().collect();
            }
            out.push(Token {
                tok: Tok::Ident(word),
                line,
            });
        } else if c[i..].starts_with(&[':', ':']) {
            out.push(Token {
                tok: Tok::PathSep,
                line,
            });
            i += 2;
        } else {
            out.push(Token {
                tok: Tok::Punct(ch),
                line,
            });
            i += 1;
        }
    }
    out
}

/// The number of `#` of a raw string starting at `i`, if one does.
fn raw_string_start(c: &[char], i: usize) -> Option<usize> {
    if i > 0 && (c[i - 1].is_alphanumeric() || c[i - 1] == '_') {
        return None;
    }
    let mut j = i;
    if c.get(j) == Some(&'b') {
        j += 1;
    }
    if c.get(j) != Some(&'r') {
        return None;
    }
    j += 1;
    let mut hashes = 0;
    while c.get(j) == Some(&'#') {
        hashes += 1;
        j += 1;
    }
    (c.get(j) == Some(&'"')).then_some(hashes)
}

fn ident(t: &Token) -> Option<&str> {
    match &t.tok {
        Tok::Ident(s) => Some(s),
        _ => None,
    }
}

/// One source file of a crate: its module path (`["data", "load"]` for
/// `data/load.rs`), its path for messages and its tokens.
pub struct SourceFile {
    pub module: Vec<String>,
    pub shown: String,
    pub toks: Vec<Token>,
}

impl SourceFile {
    /// `rel` is the path under the crate's source root (`data/load.rs`).
    pub fn new(rel: &str, shown: String, text: &str) -> SourceFile {
        let mut module: Vec<String> = rel
            .trim_end_matches(".rs")
            .split('/')
            .map(str::to_string)
            .collect();
        if matches!(
            module.last().map(String::as_str),
            Some("mod" | "lib" | "main")
        ) {
            module.pop();
        }
        SourceFile {
            module,
            shown,
            toks: tokens(text),
        }
    }
}

/// A path the code names: where (file, line, the module it is written in)
/// and the absolute module path it resolves to (from the crate root).
#[derive(Debug, Clone)]
pub struct Reference {
    pub file: String,
    pub line: usize,
    pub from: Vec<String>,
    pub target: Vec<String>,
}

/// A `use` path as written and whether it sits in the file's own module
/// (not in an inline `mod`), for re-exports.
struct UsePath {
    segs: Vec<String>,
    alias: Option<String>,
    glob: bool,
    line: usize,
    module: Vec<String>,
    top: bool,
}

/// Every `use` path and every `crate::`/`super::`/`self::` path of a file.
fn raw_paths(f: &SourceFile) -> Vec<UsePath> {
    let t = &f.toks;
    let mut out = Vec::new();
    // The inline modules the current brace opens (None: an ordinary brace).
    let mut braces: Vec<Option<String>> = Vec::new();
    let mut i = 0;
    while i < t.len() {
        let inline: Vec<String> = braces.iter().flatten().cloned().collect();
        let mut module = f.module.clone();
        module.extend(inline.iter().cloned());
        let after_sep = i > 0 && t[i - 1].tok == Tok::PathSep;
        match &t[i].tok {
            Tok::Punct('{') => {
                let is_mod = i >= 2 && ident(&t[i - 2]) == Some("mod");
                braces.push(if is_mod {
                    ident(&t[i - 1]).map(str::to_string)
                } else {
                    None
                });
                i += 1;
            }
            Tok::Punct('}') => {
                braces.pop();
                i += 1;
            }
            Tok::Ident(w) if w == "use" && !after_sep => {
                let line = t[i].line;
                i += 1;
                let mut found = Vec::new();
                use_tree(t, &mut i, &[], &mut found);
                for (segs, alias, glob) in found {
                    out.push(UsePath {
                        segs,
                        alias,
                        glob,
                        line,
                        module: module.clone(),
                        top: inline.is_empty(),
                    });
                }
            }
            Tok::Ident(w)
                if matches!(w.as_str(), "crate" | "super" | "self")
                    && !after_sep
                    && t.get(i + 1).map(|x| &x.tok) == Some(&Tok::PathSep) =>
            {
                let line = t[i].line;
                let mut segs = vec![w.clone()];
                i += 1;
                while t.get(i).map(|x| &x.tok) == Some(&Tok::PathSep) {
                    match t.get(i + 1).and_then(ident) {
                        Some(s) => segs.push(s.to_string()),
                        None => break,
                    }
                    i += 2;
                }
                out.push(UsePath {
                    segs,
                    alias: None,
                    glob: false,
                    line,
                    module: module.clone(),
                    top: false,
                });
            }
            _ => i += 1,
        }
    }
    out
}

/// One `use` tree from `t[*i]` (after `use`), expanded into its paths:
/// (segments, `as` name, glob).
fn use_tree(
    t: &[Token],
    i: &mut usize,
    prefix: &[String],
    out: &mut Vec<(Vec<String>, Option<String>, bool)>,
) {
    let mut path = prefix.to_vec();
    while *i < t.len() {
        match &t[*i].tok {
            Tok::Punct('{') => {
                *i += 1;
                while *i < t.len() && t[*i].tok != Tok::Punct('}') {
                    use_tree(t, i, &path, out);
                    if t.get(*i).map(|x| &x.tok) == Some(&Tok::Punct(',')) {
                        *i += 1;
                    }
                }
                *i += 1;
                return;
            }
            Tok::Punct('*') => {
                *i += 1;
                out.push((path, None, true));
                return;
            }
            Tok::PathSep => *i += 1,
            Tok::Ident(s) => {
                path.push(s.clone());
                *i += 1;
                if t.get(*i).map(|x| &x.tok) == Some(&Tok::PathSep) {
                    continue;
                }
                let mut alias = None;
                if t.get(*i).and_then(ident) == Some("as") {
                    alias = t.get(*i + 1).and_then(ident).map(str::to_string);
                    *i += 2;
                }
                out.push((path, alias, false));
                return;
            }
            _ => return,
        }
    }
}

/// A crate's files and what their paths name.
pub struct Crate {
    modules: BTreeSet<Vec<String>>,
    /// Per module: names brought in by `use` at its top (name -> absolute path).
    aliases: BTreeMap<Vec<String>, BTreeMap<String, Vec<String>>>,
    /// Per module: modules glob-imported at its top.
    globs: BTreeMap<Vec<String>, Vec<Vec<String>>>,
    /// Per module: the names of items defined at its top.
    items: BTreeMap<Vec<String>, BTreeSet<String>>,
    pub references: Vec<Reference>,
}

impl Crate {
    pub fn new(files: &[SourceFile]) -> Crate {
        let modules: BTreeSet<Vec<String>> = files.iter().map(|f| f.module.clone()).collect();
        let mut krate = Crate {
            modules,
            aliases: BTreeMap::new(),
            globs: BTreeMap::new(),
            items: BTreeMap::new(),
            references: Vec::new(),
        };
        for f in files {
            krate
                .items
                .insert(f.module.clone(), top_items(&f.toks).into_iter().collect());
        }
        let mut found = Vec::new();
        for f in files {
            for p in raw_paths(f) {
                let Some(target) = krate.absolute(&p.module, &p.segs) else {
                    continue;
                };
                if p.top && !p.glob {
                    let name = p.alias.clone().or_else(|| p.segs.last().cloned());
                    if let Some(name) = name.filter(|n| n != "self") {
                        let entry = krate.aliases.entry(p.module.clone()).or_default();
                        entry.insert(name, target.clone());
                    }
                }
                if p.top && p.glob {
                    krate
                        .globs
                        .entry(p.module.clone())
                        .or_default()
                        .push(target.clone());
                }
                found.push(Reference {
                    file: f.shown.clone(),
                    line: p.line,
                    from: p.module.clone(),
                    target,
                });
            }
        }
        for r in &mut found {
            r.target = krate.canonical(&r.target);
        }
        krate.references = found;
        krate
    }

    /// The absolute path `segs` names when written in module `at`; None for
    /// an external crate's path.
    fn absolute(&self, at: &[String], segs: &[String]) -> Option<Vec<String>> {
        let first = segs.first()?;
        let (mut path, rest) = match first.as_str() {
            "crate" => (Vec::new(), &segs[1..]),
            "super" | "self" => (at.to_vec(), segs),
            _ => {
                let mut child = at.to_vec();
                child.push(first.clone());
                if !self.modules.contains(&child) {
                    return None;
                }
                (at.to_vec(), segs)
            }
        };
        for s in rest {
            match s.as_str() {
                "super" => {
                    path.pop();
                }
                "self" => {}
                _ => path.push(s.clone()),
            }
        }
        Some(path)
    }

    /// `path` with re-exports followed: a name a module only re-exports is
    /// replaced by the path of what it re-exports, until the path names a
    /// module or an item the module defines.
    fn canonical(&self, path: &[String]) -> Vec<String> {
        let mut path = path.to_vec();
        for _ in 0..16 {
            let mut k = 0;
            while k < path.len() && self.modules.contains(&path[..=k]) {
                k += 1;
            }
            // path[..k] is a module; path[k] (if any) is a name in it.
            if k == path.len() {
                return path;
            }
            let module = path[..k].to_vec();
            let name = &path[k];
            if self.items.get(&module).is_some_and(|s| s.contains(name)) {
                return path;
            }
            if let Some(target) = self.aliases.get(&module).and_then(|a| a.get(name)) {
                let mut next = target.clone();
                next.extend(path[k + 1..].iter().cloned());
                if next == path {
                    return path;
                }
                path = next;
                continue;
            }
            let from_glob = self.globs.get(&module).and_then(|gs| {
                gs.iter().find(|g| {
                    self.items.get(*g).is_some_and(|s| s.contains(name))
                        || self.aliases.get(*g).is_some_and(|a| a.contains_key(name))
                })
            });
            match from_glob {
                Some(g) => {
                    let mut next = g.clone();
                    next.extend(path[k..].iter().cloned());
                    path = next;
                }
                None => return path,
            }
        }
        path
    }
}

/// Names of the items a file defines outside any brace.
fn top_items(t: &[Token]) -> Vec<String> {
    let mut depth = 0usize;
    let mut out = Vec::new();
    for (i, tok) in t.iter().enumerate() {
        match &tok.tok {
            Tok::Punct('{') => depth += 1,
            Tok::Punct('}') => depth = depth.saturating_sub(1),
            Tok::Ident(w) if depth == 0 => {
                let kind = matches!(
                    w.as_str(),
                    "fn" | "struct"
                        | "enum"
                        | "trait"
                        | "const"
                        | "static"
                        | "type"
                        | "mod"
                        | "union"
                );
                if kind {
                    if let Some(name) = t.get(i + 1).and_then(ident) {
                        out.push(name.to_string());
                    }
                }
                if w == "macro_rules" {
                    if let Some(name) = t.get(i + 2).and_then(ident) {
                        out.push(name.to_string());
                    }
                }
            }
            _ => {}
        }
    }
    out
}

/// A function with a body: its name, first line and length in lines.
pub struct FnSpan {
    pub name: String,
    pub line: usize,
    pub lines: usize,
}

/// Every function with a body (nested ones too), with its length from the
/// `fn` line to the closing brace.
pub fn functions(t: &[Token]) -> Vec<FnSpan> {
    let mut out = Vec::new();
    for (i, tok) in t.iter().enumerate() {
        if ident(tok) != Some("fn") {
            continue;
        }
        let Some(name) = t.get(i + 1).and_then(ident) else {
            continue;
        };
        // The body is the first `{` outside parentheses and brackets; a `;` first: no body.
        let mut depth = 0i32;
        let mut j = i + 2;
        let mut open = None;
        while j < t.len() {
            match t[j].tok {
                Tok::Punct('(' | '[' | '<') => depth += 1,
                Tok::Punct(')' | ']') => depth -= 1,
                Tok::Punct('>') if depth > 0 && t[j - 1].tok != Tok::Punct('-') => depth -= 1,
                Tok::Punct(';') if depth <= 0 => break,
                Tok::Punct('{') if depth <= 0 => {
                    open = Some(j);
                    break;
                }
                _ => {}
            }
            j += 1;
        }
        let Some(open) = open else { continue };
        let mut level = 0;
        for k in open..t.len() {
            match t[k].tok {
                Tok::Punct('{') => level += 1,
                Tok::Punct('}') => {
                    level -= 1;
                    if level == 0 {
                        out.push(FnSpan {
                            name: name.to_string(),
                            line: tok.line,
                            lines: t[k].line - tok.line + 1,
                        });
                        break;
                    }
                }
                _ => {}
            }
        }
    }
    out
}
