//! Reading tree files into a [`TreeDef`]: subtrees inlined, parameters checked against the
//! primitives' specs, every problem reported as `FILE:LINE:COL: message`.

use super::spec::{ParallelPolicy, TreeFile, TreeNode};
use crate::diag::{Diagnostics, SourceMap, file_error, yaml_error};
use crate::params::{ExprContext, Params, params_from_yaml};
use crate::plugin::{PluginKind, Registry};
use crate::script::ScriptOrigin;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Types of a resolved node.
#[derive(Clone, Debug)]
pub enum NodeKind {
    /// `sequence`
    Sequence,
    /// `fallback`
    Fallback,
    /// `reactive_sequence`
    ReactiveSequence,
    /// `reactive_fallback`
    ReactiveFallback,
    /// `parallel` with a policy.
    Parallel(ParallelPolicy),
    /// `timeout` [s]
    Timeout(f64),
    /// `retry` with the number of tries.
    Retry(u32),
    /// `invert`
    Invert,
    /// `always_succeed`
    AlwaysSucceed,
    /// `wait` [s]
    Wait(f64),
    /// `condition`
    Condition {
        /// Rhai source.
        source: String,
        /// Where it was written.
        origin: ScriptOrigin,
    },
    /// `action`
    Action {
        /// Primitive name.
        primitive: String,
        /// Checked parameters.
        params: Params,
    },
    /// `script`
    Script {
        /// The script file.
        file: PathBuf,
        /// Its parameters, as a Rhai map.
        params: rhai::Map,
    },
}

/// One resolved node.
#[derive(Clone, Debug)]
pub struct NodeDef {
    /// Type and payload.
    pub kind: NodeKind,
    /// Child indices into [`TreeDef::nodes`].
    pub children: Vec<usize>,
    /// A short label (`push_insert`, `depth() > 0.028`).
    pub label: String,
    /// The file it came from and its key path there.
    pub source: Arc<SourceMap>,
    /// Key path in that file.
    pub path: String,
}

/// A whole tree, subtrees inlined, as an arena.
#[derive(Clone, Debug, Default)]
pub struct TreeDef {
    /// Name from the root file.
    pub name: String,
    /// All nodes.
    pub nodes: Vec<NodeDef>,
    /// Index of the root node.
    pub root: usize,
    /// Every file read.
    pub files: Vec<PathBuf>,
}

/// Deepest nesting of subtree files (the root file is level 0).
pub const MAX_SUBTREE_DEPTH: usize = 32;

/// Most nodes of a tree with its subtrees inlined.
pub const MAX_TREE_NODES: usize = 10_000;

/// Deepest nesting of nodes (the root is depth 1), subtrees inlined. Building, ticking and
/// drawing a tree recurse once per level: this keeps them far from a worker thread's stack limit.
pub const MAX_TREE_DEPTH: usize = 256;

struct Loader<'a> {
    registry: &'a Registry,
    expr: ExprContext<'a>,
    stack: Vec<PathBuf>,
    def: TreeDef,
    diags: Diagnostics,
    /// Nesting of the node being read.
    depth: usize,
    /// Set once a limit was passed: nothing more is read.
    aborted: bool,
}

/// Loads and checks a tree file. `expr.vars` holds the task's variables (`None` when the file is
/// validated on its own).
pub fn load_tree(path: &Path, registry: &Registry, expr: &ExprContext<'_>) -> Result<TreeDef, Diagnostics> {
    let mut l = Loader {
        registry,
        expr: expr.clone(),
        stack: Vec::new(),
        def: TreeDef::default(),
        diags: Diagnostics::default(),
        depth: 0,
        aborted: false,
    };
    match l.file(path, None) {
        Some((name, root)) => {
            l.def.name = name;
            l.def.root = root;
        }
        None if l.diags.is_empty() => l.diags.push(file_error(path, "tree could not be loaded")),
        None => {}
    }
    l.diags.into_result()?;
    Ok(l.def)
}

impl Loader<'_> {
    /// Reads one file; returns its name and root index. `from` locates the including node.
    fn file(&mut self, path: &Path, from: Option<(&SourceMap, &str)>) -> Option<(String, usize)> {
        let fail = |this: &mut Self, msg: String| {
            match from {
                Some((map, p)) => this.diags.push(map.error(p, msg)),
                None => this.diags.push(file_error(path, msg)),
            }
            None
        };
        let text = match crate::files::read_text(path) {
            Ok(t) => t,
            Err(e) => return fail(self, format!("cannot read tree file {}: {e}", path.display())),
        };
        let canon = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
        if self.stack.contains(&canon) {
            return fail(self, format!("subtree {} includes itself", path.display()));
        }
        if self.stack.len() > MAX_SUBTREE_DEPTH {
            self.aborted = true;
            return fail(
                self,
                format!("subtree {}: subtrees nest more than {MAX_SUBTREE_DEPTH} files deep", path.display()),
            );
        }
        let file: TreeFile = match serde_yaml::from_str(&text) {
            Ok(f) => f,
            Err(e) => {
                self.diags.push(yaml_error(path, &e));
                return None;
            }
        };
        self.stack.push(canon);
        self.def.files.push(path.to_path_buf());
        let map = Arc::new(SourceMap::new(path, &text));
        let root = self.node(&file.root, &map, "root");
        self.stack.pop();
        let name = file.name.unwrap_or_else(|| {
            path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()
        });
        root.map(|r| (name, r))
    }

    fn push(&mut self, kind: NodeKind, label: String, map: &Arc<SourceMap>, path: &str) -> usize {
        if self.def.nodes.len() == MAX_TREE_NODES && !self.aborted {
            self.aborted = true;
            self.diags.push(map.error(
                path,
                format!(
                    "the tree has more than {MAX_TREE_NODES} nodes with its subtrees inlined \
                     (a subtree included several times at each level multiplies)"
                ),
            ));
        }
        self.def.nodes.push(NodeDef {
            kind,
            children: Vec::new(),
            label,
            source: map.clone(),
            path: path.to_string(),
        });
        self.def.nodes.len() - 1
    }

    fn composite(
        &mut self,
        kind: NodeKind,
        children: &[TreeNode],
        map: &Arc<SourceMap>,
        path: &str,
        key: &str,
    ) -> Option<usize> {
        let label = key.to_string();
        if children.is_empty() {
            self.diags.push(map.error(path, format!("`{key}` needs at least one child")));
            return None;
        }
        let id = self.push(kind, label, map, path);
        let mut ok = true;
        for (i, c) in children.iter().enumerate() {
            match self.node(c, map, &format!("{path}.{key}[{i}]")) {
                Some(cid) => self.def.nodes[id].children.push(cid),
                None => ok = false,
            }
        }
        ok.then_some(id)
    }

    fn decorator(
        &mut self,
        kind: NodeKind,
        label: String,
        child: &TreeNode,
        map: &Arc<SourceMap>,
        path: &str,
        child_path: String,
    ) -> Option<usize> {
        let id = self.push(kind, label, map, path);
        let c = self.node(child, map, &child_path)?;
        self.def.nodes[id].children.push(c);
        Some(id)
    }

    fn seconds(&mut self, s: f64, map: &SourceMap, path: &str, what: &str) -> bool {
        if !(s.is_finite() && s >= 0.0) {
            self.diags.push(
                map.error(
                    path,
                    format!("`{what}` must be a finite, non-negative number of seconds, got {s}"),
                ),
            );
            return false;
        }
        true
    }

    fn node(&mut self, n: &TreeNode, map: &Arc<SourceMap>, path: &str) -> Option<usize> {
        if self.aborted {
            return None;
        }
        if self.depth >= MAX_TREE_DEPTH {
            self.aborted = true;
            self.diags.push(map.error(
                path,
                format!("the tree nests more than {MAX_TREE_DEPTH} nodes deep with its subtrees inlined"),
            ));
            return None;
        }
        self.depth += 1;
        let id = self.node_inner(n, map, path);
        self.depth -= 1;
        if self.aborted { None } else { id }
    }

    fn node_inner(&mut self, n: &TreeNode, map: &Arc<SourceMap>, path: &str) -> Option<usize> {
        match n {
            TreeNode::Sequence(c) => self.composite(NodeKind::Sequence, c, map, path, "sequence"),
            TreeNode::Fallback(c) => self.composite(NodeKind::Fallback, c, map, path, "fallback"),
            TreeNode::ReactiveSequence(c) => {
                self.composite(NodeKind::ReactiveSequence, c, map, path, "reactive_sequence")
            }
            TreeNode::ReactiveFallback(c) => {
                self.composite(NodeKind::ReactiveFallback, c, map, path, "reactive_fallback")
            }
            TreeNode::Parallel { policy, children } => {
                let p = format!("{path}.parallel");
                let label = match policy {
                    ParallelPolicy::All => "parallel (all)",
                    ParallelPolicy::Any => "parallel (any)",
                };
                let id = self.composite(NodeKind::Parallel(*policy), children, map, &p, "children")?;
                self.def.nodes[id].label = label.to_string();
                Some(id)
            }
            TreeNode::Timeout { seconds, child } => {
                let p = format!("{path}.timeout.seconds");
                if !self.seconds(*seconds, map, &p, "timeout.seconds") {
                    return None;
                }
                self.decorator(
                    NodeKind::Timeout(*seconds),
                    format!("timeout {seconds} s"),
                    child,
                    map,
                    path,
                    format!("{path}.timeout.child"),
                )
            }
            TreeNode::Retry { attempts, child } => {
                if *attempts == 0 {
                    self.diags.push(
                        map.error(&format!("{path}.retry.attempts"), "`retry.attempts` must be at least 1"),
                    );
                    return None;
                }
                self.decorator(
                    NodeKind::Retry(*attempts),
                    format!("retry x{attempts}"),
                    child,
                    map,
                    path,
                    format!("{path}.retry.child"),
                )
            }
            TreeNode::Invert(c) => {
                self.decorator(NodeKind::Invert, "invert".into(), c, map, path, format!("{path}.invert"))
            }
            TreeNode::AlwaysSucceed(c) => self.decorator(
                NodeKind::AlwaysSucceed,
                "always_succeed".into(),
                c,
                map,
                path,
                format!("{path}.always_succeed"),
            ),
            TreeNode::Wait { seconds } => {
                if !self.seconds(*seconds, map, &format!("{path}.wait.seconds"), "wait.seconds") {
                    return None;
                }
                Some(self.push(NodeKind::Wait(*seconds), format!("wait {seconds} s"), map, path))
            }
            TreeNode::Condition(src) => {
                let p = format!("{path}.condition");
                let (line, col) = map.position(&p);
                // The expression starts after `condition: ` (and a quote when quoted): close
                // enough to point at it; Rhai's column is added on top.
                let origin =
                    ScriptOrigin { file: map.file().to_path_buf(), line, col: col + "condition: ".len() };
                if let Err(e) = self.expr.engine.engine().compile_expression(src) {
                    let err = origin.error(e.position(), format!("condition `{src}`: {}", e.0));
                    self.diags.push(err.into());
                    return None;
                }
                Some(self.push(NodeKind::Condition { source: src.clone(), origin }, src.clone(), map, path))
            }
            TreeNode::Action(a) => {
                let p = format!("{path}.action");
                let Some(specs) = self.registry.params(PluginKind::Primitive, &a.primitive) else {
                    let known = self.registry.names(PluginKind::Primitive).join(", ");
                    self.diags.push(map.error(
                        &format!("{p}.primitive"),
                        format!("unknown primitive `{}`; expected one of: {known}", a.primitive),
                    ));
                    return None;
                };
                let owner = format!("primitive `{}`", a.primitive);
                match params_from_yaml(
                    specs,
                    false,
                    &a.params,
                    map,
                    &format!("{p}.params"),
                    &owner,
                    &self.expr,
                ) {
                    Ok(params) => {
                        let label = a.name.clone().unwrap_or_else(|| a.primitive.clone());
                        Some(self.push(
                            NodeKind::Action { primitive: a.primitive.clone(), params },
                            label,
                            map,
                            path,
                        ))
                    }
                    Err(d) => {
                        self.diags.extend(d);
                        None
                    }
                }
            }
            TreeNode::Script(s) => {
                let p = format!("{path}.script.file");
                let file = relative(map.file(), &s.file);
                if let Err(e) = crate::files::check_regular(&file, crate::files::TEXT_FILE_MAX_BYTES) {
                    let msg = if e.not_found {
                        format!("script file {} not found", file.display())
                    } else {
                        format!("script file {}: {e}", file.display())
                    };
                    self.diags.push(map.error(&p, msg));
                    return None;
                }
                let mut params = rhai::Map::new();
                for (k, v) in &s.params {
                    let (Some(k), Ok(d)) = (k.as_str(), rhai::serde::to_dynamic(v)) else {
                        self.diags.push(map.error(
                            &format!("{path}.script.params"),
                            "script parameters must be a mapping of names to values",
                        ));
                        return None;
                    };
                    params.insert(k.into(), d);
                }
                let label = s.name.clone().unwrap_or_else(|| {
                    file.file_stem().map(|x| x.to_string_lossy().into_owned()).unwrap_or_default()
                });
                Some(self.push(NodeKind::Script { file, params }, label, map, path))
            }
            TreeNode::Subtree(f) => {
                let p = format!("{path}.subtree");
                let file = relative(map.file(), f);
                self.file(&file, Some((map, &p))).map(|(_, id)| id)
            }
        }
    }
}

/// Kept here for the paths that name it; the helper lives in [`crate::files`].
pub use crate::files::relative;
