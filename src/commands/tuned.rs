//! `tacdiff optimize --out FILE`: the tuned skill as files that run as they are: a task file at
//! FILE (`tacdiff run FILE`) and beside it its tree, STEM.tree.yaml, which is the task's tree
//! file with the tuned primitive's parameters set. Every path in both (object, subtrees,
//! scripts, plugin libraries, path parameters) is rewritten to resolve from FILE's folder.

use anyhow::Context;
use serde_yaml::{Mapping, Value};
use std::path::{Component, Path, PathBuf};
use tacdiff_core::params::ParamKind;
use tacdiff_core::plugin::{PluginKind, Registry};
use tacdiff_core::task::LoadedTask;
use tacdiff_core::tree::load::{NodeKind, relative};

/// The files written.
pub struct Written {
    /// The task file.
    pub task: PathBuf,
    /// Its tree.
    pub tree: PathBuf,
}

/// Writes the task and tree files; `tuned` maps the primitive's parameter names to their tuned
/// values, `header` is a comment (each line starting with `#`) put on top of both.
pub fn write(
    task: &LoadedTask,
    registry: &Registry,
    primitive: &str,
    tuned: &Mapping,
    out: &Path,
    header: &str,
) -> anyhow::Result<Written> {
    let dir = out.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let dir = dir.canonicalize().map_err(|e| anyhow::anyhow!("--out {}: {e}", out.display()))?;
    let stem = out.file_stem().map_or_else(|| "tuned".to_string(), |s| s.to_string_lossy().into_owned());
    let tree_out = dir.join(format!("{stem}.tree.yaml"));
    let tree_file = relative(&task.path, &task.spec.tree);
    let tree = tuned_tree(task, primitive, tuned, &tree_file, &dir)?;
    let mut spec = serde_yaml::to_value(&task.spec)?;
    rebase_task(&mut spec, task, registry, &dir);
    drop_nulls(&mut spec);
    if let Some(m) = spec.as_mapping_mut() {
        m.insert("tree".into(), format!("{stem}.tree.yaml").into());
        if let Some(n) = task.spec.name.as_deref() {
            m.insert("name".into(), format!("{n}-tuned").into());
        }
    }
    let text = |v: &Value| serde_yaml::to_string(v).map(|t| format!("{header}{t}"));
    std::fs::write(&tree_out, text(&tree)?).with_context(|| tree_out.display().to_string())?;
    std::fs::write(out, text(&spec)?).with_context(|| out.display().to_string())?;
    Ok(Written { task: out.to_path_buf(), tree: tree_out })
}

/// The task's tree file with the first `primitive` action's parameters set to `tuned`.
fn tuned_tree(
    task: &LoadedTask,
    primitive: &str,
    tuned: &Mapping,
    tree_file: &Path,
    dir: &Path,
) -> anyhow::Result<Value> {
    let node = task
        .tree
        .nodes
        .iter()
        .find(|n| matches!(&n.kind, NodeKind::Action { primitive: p, .. } if p == primitive))
        .ok_or_else(|| anyhow::anyhow!("the task's tree has no `{primitive}` action"))?;
    let same =
        |a: &Path, b: &Path| a.canonicalize().ok().zip(b.canonicalize().ok()).is_some_and(|(a, b)| a == b);
    if !same(node.source.file(), tree_file) {
        return Err(anyhow::anyhow!(
            "--out: the tuned `{primitive}` is written in {}, a subtree of the task's tree {}; --out rewrites \
             the task's own tree file only (run without --out and copy the printed parameters there)",
            node.source.file().display(),
            tree_file.display()
        ));
    }
    let text = std::fs::read_to_string(tree_file).with_context(|| tree_file.display().to_string())?;
    let mut tree: Value = serde_yaml::from_str(&text).with_context(|| tree_file.display().to_string())?;
    let params = at_path(&mut tree, &node.path)
        .and_then(|n| n.get_mut("action"))
        .and_then(|a| a.as_mapping_mut())
        .map(|a| a.entry("params".into()).or_insert_with(|| Value::Mapping(Mapping::new())))
        .and_then(Value::as_mapping_mut)
        .ok_or_else(|| {
            anyhow::anyhow!("{}: `{}` is not an action with parameters", tree_file.display(), node.path)
        })?;
    for (k, v) in tuned {
        params.insert(k.clone(), v.clone());
    }
    rebase_tree(&mut tree, tree_file, dir);
    Ok(tree)
}

/// The value at a loader key path (`root.sequence[1]`, `root.timeout.child`).
fn at_path<'a>(v: &'a mut Value, path: &str) -> Option<&'a mut Value> {
    let mut cur = v;
    for seg in path.split('.') {
        let (key, index) = match seg.split_once('[') {
            Some((k, rest)) => (k, rest.trim_end_matches(']').parse::<usize>().ok()),
            None => (seg, None),
        };
        cur = cur.get_mut(key)?;
        if let Some(i) = index {
            cur = cur.get_mut(i)?;
        }
    }
    Some(cur)
}

/// Rewrites `subtree:` and `script: {file:}` paths of a tree read from `from` to resolve from
/// `dir`.
fn rebase_tree(v: &mut Value, from: &Path, dir: &Path) {
    match v {
        Value::Mapping(m) => {
            for (k, child) in m.iter_mut() {
                match (k.as_str(), &mut *child) {
                    (Some("subtree"), Value::String(s)) => *s = rebase(from, s, dir),
                    (Some("script"), Value::Mapping(script)) => {
                        if let Some(Value::String(s)) = script.get_mut("file") {
                            *s = rebase(from, s, dir);
                        }
                        rebase_tree(child, from, dir);
                    }
                    _ => rebase_tree(child, from, dir),
                }
            }
        }
        Value::Sequence(s) => s.iter_mut().for_each(|c| rebase_tree(c, from, dir)),
        _ => {}
    }
}

/// Rewrites a task's paths (given relative to its file) to resolve from `dir`.
fn rebase_task(spec: &mut Value, task: &LoadedTask, registry: &Registry, dir: &Path) {
    let from = task.path.as_path();
    let path_str = |v: &mut Value| {
        if let Value::String(s) = v {
            *s = rebase(from, s, dir);
        }
    };
    if let Some(o) = spec.get_mut("object") {
        path_str(o);
    }
    if let Some(Value::Sequence(libs)) = spec.get_mut("plugins") {
        libs.iter_mut().for_each(path_str);
    }
    if let Some(o) = spec.get_mut("record").and_then(|r| r.get_mut("out")) {
        path_str(o);
    }
    let plugins = [
        ("driver", "plugin", PluginKind::Driver),
        ("filter", "plugin", PluginKind::Filter),
        ("policy", "backend", PluginKind::Policy),
    ];
    for (section, name_key, kind) in plugins {
        let Some(sec) = spec.get_mut(section) else { continue };
        let Some(name) = sec.get(name_key).and_then(Value::as_str).map(str::to_string) else { continue };
        let Some(specs) = registry.params(kind, &name) else { continue };
        let Some(Value::Mapping(params)) = sec.get_mut("params") else { continue };
        for s in specs.iter().filter(|s| s.kind == ParamKind::Path) {
            if let Some(v) = params.get_mut(s.name) {
                path_str(v);
            }
        }
    }
}

/// Removes the keys whose value is null (what the task left out), so the file reads as written.
fn drop_nulls(v: &mut Value) {
    if let Value::Mapping(m) = v {
        m.retain(|_, c| !c.is_null());
        m.iter_mut().for_each(|(_, c)| drop_nulls(c));
    }
}

/// `name` (relative to the file `from`) as a path relative to the folder `dir` (absolute).
fn rebase(from: &Path, name: &str, dir: &Path) -> String {
    let p = relative(from, name);
    let abs = p.canonicalize().or_else(|_| std::path::absolute(&p)).unwrap_or(p);
    relative_to(&abs, dir).display().to_string()
}

/// `target` relative to `base`, both absolute.
fn relative_to(target: &Path, base: &Path) -> PathBuf {
    let t: Vec<Component> = target.components().collect();
    let b: Vec<Component> = base.components().collect();
    let common = t.iter().zip(&b).take_while(|(x, y)| x == y).count();
    let mut out = PathBuf::new();
    for _ in common..b.len() {
        out.push("..");
    }
    for c in &t[common..] {
        out.push(c.as_os_str());
    }
    if out.as_os_str().is_empty() { PathBuf::from(".") } else { out }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_paths_climb_to_the_common_folder() {
        assert_eq!(
            relative_to(Path::new("/a/b/c.yaml"), Path::new("/a/x/y")),
            PathBuf::from("../../b/c.yaml")
        );
        assert_eq!(relative_to(Path::new("/a/b"), Path::new("/a/b")), PathBuf::from("."));
        assert_eq!(relative_to(Path::new("/a/b/c"), Path::new("/a")), PathBuf::from("b/c"));
    }

    #[test]
    fn key_paths_reach_into_sequences() {
        let mut v: Value =
            serde_yaml::from_str("root:\n  sequence:\n    - subtree: a.yaml\n    - action: {primitive: p}\n")
                .expect("yaml");
        let n = at_path(&mut v, "root.sequence[1]").expect("found");
        assert_eq!(n["action"]["primitive"], "p");
        assert!(at_path(&mut v, "root.sequence[7]").is_none());
    }
}
