//! The documentation cannot drift from what works: every YAML block in README.md and doc/ is a
//! repository file quoted exactly between `<!-- BEGIN path -->` and `<!-- END -->`, the quoted
//! trees and tasks validate, the quoted insertion tasks reach a success floor on evaluation seeds,
//! and the commands and paths the docs name exist.

use std::collections::BTreeSet;
use std::path::Path;

mod common;
use common::{root, tacdiff, text};

/// The documents this test owns. `doc/plugins.md` is checked by `tests/plugins.rs` (it quotes Rust
/// and TOML), `doc/install.md` by its own test.
fn documents() -> Vec<String> {
    let mut docs = vec!["README.md".to_string()];
    let mut more: Vec<String> = std::fs::read_dir(root().join("doc"))
        .expect("doc folder")
        .flatten()
        .filter_map(|e| e.file_name().to_str().map(str::to_string))
        .filter(|n| n.ends_with(".md") && n != "plugins.md" && n != "install.md")
        .map(|n| format!("doc/{n}"))
        .collect();
    more.sort();
    docs.extend(more);
    docs
}

/// One fenced block: where it starts (1-based line of the fence), its language, its text, and the
/// file it quotes when a BEGIN marker stands right above it.
struct Block {
    doc: String,
    line: usize,
    lang: String,
    body: String,
    quotes: Option<String>,
    closed_by_end: bool,
}

fn blocks(doc: &str) -> Vec<Block> {
    let content = std::fs::read_to_string(root().join(doc)).unwrap_or_else(|e| panic!("{doc}: {e}"));
    let lines: Vec<&str> = content.split_inclusive('\n').collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        let l = lines[i].trim_end_matches('\n');
        if let Some(lang) = l.strip_prefix("```") {
            let quotes = (i > 0)
                .then(|| lines[i - 1].trim_end())
                .and_then(|p| p.strip_prefix("<!-- BEGIN "))
                .and_then(|p| p.strip_suffix(" -->"))
                .map(str::to_string);
            let start = i;
            let mut body = String::new();
            i += 1;
            while i < lines.len() && lines[i].trim_end() != "```" {
                body.push_str(lines[i]);
                i += 1;
            }
            let closed_by_end = lines.get(i + 1).is_some_and(|l| l.trim_end() == "<!-- END -->");
            out.push(Block {
                doc: doc.to_string(),
                line: start + 1,
                lang: lang.trim().to_string(),
                body,
                quotes,
                closed_by_end,
            });
        }
        i += 1;
    }
    out
}

fn all_blocks() -> Vec<Block> {
    documents().iter().flat_map(|d| blocks(d)).collect()
}

/// Every quoted repository file, in order of first appearance.
fn quoted_files() -> Vec<String> {
    let mut seen = BTreeSet::new();
    all_blocks().into_iter().filter_map(|b| b.quotes).filter(|q| seen.insert(q.clone())).collect()
}

#[test]
fn every_yaml_block_is_a_quoted_repository_file() {
    let mut failures = Vec::new();
    let blocks = all_blocks();
    for b in &blocks {
        let at = format!("{}:{}", b.doc, b.line);
        match &b.quotes {
            Some(file) => {
                if !b.closed_by_end {
                    failures.push(format!("{at}: the quote of {file} has no `<!-- END -->` after its closing fence"));
                }
                match std::fs::read_to_string(root().join(file)) {
                    Ok(actual) if actual == b.body => {}
                    Ok(_) => failures.push(format!("{at}: the quote of {file} differs from the file (copy it again)")),
                    Err(e) => failures.push(format!("{at}: quotes {file}, which cannot be read: {e}")),
                }
            }
            None if b.lang == "yaml" || b.lang == "yml" => failures.push(format!(
                "{at}: a YAML block that is not a repository file; put it in a file and quote it between `<!-- BEGIN path -->` and `<!-- END -->`"
            )),
            None => {}
        }
    }
    assert!(blocks.iter().any(|b| b.quotes.is_some()), "no quoted files found at all");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// A tree (`root:`) or a task (`tree:`), as opposed to objects, experiment configs, job specs.
fn is_tree_or_task(file: &str) -> bool {
    file.ends_with(".yaml")
        && std::fs::read_to_string(root().join(file))
            .is_ok_and(|t| t.lines().any(|l| l.starts_with("root:") || l.starts_with("tree:")))
}

#[test]
fn quoted_trees_and_tasks_validate() {
    // The plugin-kinds example needs its two libraries built first: tests/plugin_kinds.rs builds,
    // validates and runs it, and tests/plugins_outside.rs runs it from builds outside the checkout.
    let needs_built_plugins = |f: &str| f.starts_with("doc/examples/plugin-kinds/");
    let files: Vec<String> =
        quoted_files().into_iter().filter(|f| is_tree_or_task(f) && !needs_built_plugins(f)).collect();
    assert!(files.len() >= 3, "only {files:?} quoted");
    let args: Vec<&str> = std::iter::once("validate").chain(files.iter().map(String::as_str)).collect();
    let out = tacdiff(&args);
    assert!(out.status.success(), "tacdiff {}:\n{}", args.join(" "), text(&out.stderr));
}

/// Success floors of the insertion examples the docs quote: (task, trials from seed 100000, at
/// least this many successes). The floors sit at or below the rates measured over 100 seeds
/// (doc/status.md, doc/expert.md), so a failure means the example broke, not bad luck; the seeds
/// are fixed, so the count is deterministic on one machine.
const FLOORS: &[(&str, u32, u64)] =
    &[("trees/tasks/cuboid-expert.yaml", 3, 3), ("trees/tasks/bar-expert.yaml", 4, 4)];

#[test]
fn quoted_insertion_tasks_reach_their_success_floor() {
    let quoted = quoted_files();
    let tasks: Vec<&String> =
        quoted.iter().filter(|f| f.starts_with("trees/tasks/") && f.ends_with("-expert.yaml")).collect();
    let mut failures = Vec::new();
    for task in &tasks {
        let Some(&(_, trials, floor)) = FLOORS.iter().find(|(t, _, _)| t == task) else {
            failures.push(format!("{task} is quoted as an insertion example but has no success floor here"));
            continue;
        };
        let n = trials.to_string();
        let out = tacdiff(&["run", task, "--trials", &n, "--seed", "100000", "--jobs", "2", "--json"]);
        let v: serde_json::Value = match serde_json::from_slice(&out.stdout) {
            Ok(v) => v,
            Err(e) => {
                failures.push(format!("{task}: no JSON summary ({e}): {}", text(&out.stderr)));
                continue;
            }
        };
        let successes = v["successes"].as_u64().unwrap_or(0);
        println!("{task}: {successes} / {trials} from seed 100000 (floor {floor})");
        if successes < floor {
            failures.push(format!(
                "{task}: {successes} / {trials} succeeded from seed 100000, below the floor {floor}"
            ));
        }
    }
    // Every quoted tree runs: some quoted insertion task uses it.
    for tree in quoted.iter().filter(|f| is_tree_or_task(f) && !f.starts_with("trees/tasks/")) {
        let Some(name) = Path::new(tree).file_name().and_then(|n| n.to_str()) else { continue };
        let used = tasks.iter().any(|t| {
            std::fs::read_to_string(root().join(t))
                .is_ok_and(|s| s.lines().any(|l| l.starts_with("tree:") && l.trim_end().ends_with(name)))
        });
        if !used && tree.starts_with("trees/") {
            failures.push(format!("{tree} is quoted but no quoted insertion task runs it"));
        }
    }
    assert!(!tasks.is_empty(), "no insertion task quoted");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Repository paths named in code blocks and in `code` spans: they must exist (placeholders,
/// globs and outputs are left out).
fn named_paths(doc: &str, content: &str) -> Vec<String> {
    const ROOTS: &[&str] = &["trees/", "doc/", "plugins/", "core/", "src/", "tests/", ".ci/", "skills/"];
    let mut out = Vec::new();
    for (n, line) in content.lines().enumerate() {
        let line = &without_link_targets(line);
        let mut prev = "";
        for raw in line
            .split(|c: char| c.is_whitespace() || c == '`' || c == '(' || c == ')' || c == '[' || c == ']')
        {
            // `tests/executor.rs::name` names a test in a file: the file is what must exist.
            let raw_path = raw.split("::").next().unwrap_or(raw);
            let tok = raw_path
                .trim_start_matches(['"', '\''])
                .trim_end_matches(['"', '\'', ',', ';', ':', '.', '|']);
            let output = matches!(prev, "-o" | "--out" | ">");
            prev = raw;
            if output || !ROOTS.iter().any(|r| tok.starts_with(r)) {
                continue;
            }
            if tok.contains(['*', '<', '>', '{', '}', '$', '=', '#'])
                || tok.chars().any(|c| c.is_ascii_uppercase())
                    && !tok.ends_with(".md")
                    && !tok.contains("NOTICE")
            {
                continue;
            }
            out.push(format!("{doc}:{}: {tok}", n + 1));
        }
    }
    out
}

/// The line without the targets of Markdown links (`[text](target)`): a link may name a page
/// another change adds; the paths that matter are the ones a reader types.
fn without_link_targets(line: &str) -> String {
    let mut out = String::new();
    let mut rest = line;
    while let Some(i) = rest.find("](") {
        out.push_str(&rest[..=i]);
        rest = &rest[i + 2..];
        rest = rest.find(')').map_or("", |j| &rest[j + 1..]);
    }
    out.push_str(rest);
    out
}

#[test]
fn paths_and_commands_in_the_docs_exist() {
    let mut failures = Vec::new();
    let mut commands = BTreeSet::new();
    for doc in documents() {
        let content = std::fs::read_to_string(root().join(&doc)).expect("doc");
        for at in named_paths(&doc, &content) {
            let path = at.rsplit(": ").next().unwrap_or_default();
            // Links in doc/ are relative to doc/, in README.md to the root; code names root paths.
            if !root().join(path).exists() && !root().join("doc").join(path).exists() {
                failures.push(format!("{at}: no such file in the repository"));
            }
        }
        for b in blocks(&doc).iter().filter(|b| b.quotes.is_none() && b.lang != "yaml") {
            for line in b.body.lines() {
                let words: Vec<&str> = line.split_whitespace().collect();
                for (i, w) in words.iter().enumerate() {
                    if *w != "tacdiff" && *w != "$B" && !w.ends_with("/tacdiff") {
                        continue;
                    }
                    let sub: Vec<&str> = words[i + 1..]
                        .iter()
                        .skip_while(|a| a.starts_with('-'))
                        .take_while(|a| {
                            a.chars().all(|c| c.is_ascii_lowercase() || c == '-') && !a.starts_with('-')
                        })
                        .take(2)
                        .copied()
                        .collect();
                    if !sub.is_empty() {
                        commands.insert((format!("{}:{}", b.doc, b.line), sub.join(" ")));
                    }
                }
            }
        }
    }
    // One `--help` per command that has subcommands, not one per line: the binary starts slowly
    // in debug builds. A second word that is no subcommand is an argument (`tacdiff serve MODEL`).
    let top = subcommands(&[]);
    let mut nested = std::collections::BTreeMap::new();
    for (at, cmd) in &commands {
        let mut words = cmd.split(' ');
        let first = words.next().unwrap_or_default();
        if !top.contains(first) {
            failures.push(format!("{at}: `tacdiff {first}` is not a command (tacdiff --help lists {top:?})"));
            continue;
        }
        if let Some(second) = words.next() {
            let subs = nested.entry(first.to_string()).or_insert_with(|| subcommands(&[first]));
            if !subs.is_empty() && !subs.contains(second) && second != "help" {
                // Commands such as `experiment` take a file or a subcommand; a lowercase word
                // that names neither is a stale subcommand.
                let exists = root().join(second).exists();
                if !exists {
                    failures.push(format!("{at}: `tacdiff {first} {second}` is not a command ({subs:?})"));
                }
            }
        }
    }
    assert!(commands.len() >= 5, "only {} commands found", commands.len());
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The subcommands `tacdiff ARGS --help` lists under `Commands:` (empty for a leaf command).
fn subcommands(args: &[&str]) -> BTreeSet<String> {
    let out = tacdiff(&[args, &["--help"]].concat());
    assert!(out.status.success(), "tacdiff {} --help: {}", args.join(" "), text(&out.stderr));
    let help = text(&out.stdout);
    help.split("Commands:")
        .nth(1)
        .map(|c| {
            c.lines()
                .skip(1)
                .take_while(|l| l.starts_with("  "))
                .filter_map(|l| l.split_whitespace().next())
                .map(str::to_string)
                .collect()
        })
        .unwrap_or_default()
}

/// doc/design.md's crate table names every workspace member, and its `skills` row every built-in
/// primitive, so the lists cannot fall behind the code.
#[test]
fn design_names_every_crate_and_primitive() {
    let design = std::fs::read_to_string(root().join("doc/design.md")).expect("design");
    let manifest = std::fs::read_to_string(root().join("Cargo.toml")).expect("manifest");
    let members = manifest.split("members = [").nth(1).and_then(|m| m.split(']').next()).expect("members");
    let mut missing = Vec::new();
    for m in members.split(',').map(|m| m.trim().trim_matches('"')).filter(|m| !m.is_empty()) {
        if !design.contains(&format!("`{m}`")) && !design.contains(&format!("`{m}` (")) {
            missing.push(format!("crate {m}"));
        }
    }
    let out = tacdiff(&["primitives", "--json"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    let skills_row =
        design.lines().find(|l| l.starts_with("| `skills`")).expect("design.md has a `skills` row");
    let primitives: Vec<&str> = v["plugins"]
        .as_array()
        .expect("plugins")
        .iter()
        .filter(|p| p["kind"] == "primitive")
        .filter_map(|p| p["name"].as_str())
        .collect();
    assert!(primitives.len() >= 7, "{primitives:?}");
    for p in primitives {
        if !skills_row.split(|c: char| !c.is_ascii_alphanumeric() && c != '_').any(|w| w == p) {
            missing.push(format!("primitive {p}"));
        }
    }
    assert!(missing.is_empty(), "doc/design.md does not name: {}", missing.join(", "));
}
