//! Graphviz rendering of a tree (`tacdiff tree TASK.yaml --dot`).

use super::load::{NodeKind, TreeDef};
use std::fmt::Write;

fn escape(s: &str) -> String {
    s.replace('\\', "\\\\").replace('"', "\\\"")
}

/// The tree as a DOT digraph: composites as boxes, conditions as ellipses, actions as rounded
/// boxes, decorators as diamonds.
pub fn to_dot(def: &TreeDef) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "digraph \"{}\" {{", escape(&def.name));
    let _ = writeln!(out, "  rankdir=TB;\n  node [fontname=\"Helvetica\", fontsize=11];");
    for (i, n) in def.nodes.iter().enumerate() {
        let (shape, style) = match n.kind {
            NodeKind::Sequence
            | NodeKind::Fallback
            | NodeKind::ReactiveSequence
            | NodeKind::ReactiveFallback
            | NodeKind::Parallel(_) => ("box", "filled"),
            NodeKind::Timeout(_) | NodeKind::Retry(_) | NodeKind::Invert | NodeKind::AlwaysSucceed => {
                ("diamond", "solid")
            }
            NodeKind::Condition { .. } => ("ellipse", "solid"),
            NodeKind::Wait(_) => ("octagon", "solid"),
            NodeKind::Action { .. } | NodeKind::Script { .. } => ("box", "rounded"),
        };
        let glyph = match n.kind {
            NodeKind::Sequence => "-> ",
            NodeKind::Fallback => "? ",
            NodeKind::ReactiveSequence => "->* ",
            NodeKind::ReactiveFallback => "?* ",
            _ => "",
        };
        let _ =
            writeln!(out, "  n{i} [label=\"{glyph}{}\", shape={shape}, style={style}];", escape(&n.label));
    }
    for (i, n) in def.nodes.iter().enumerate() {
        for c in &n.children {
            let _ = writeln!(out, "  n{i} -> n{c};");
        }
    }
    out.push_str("}\n");
    out
}
