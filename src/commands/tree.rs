//! `tacdiff tree`.

use super::report;
use super::validate::{check_tree, is_tree_file};
use std::path::Path;
use std::process::ExitCode;
use tacdiff_core::task::load_task;
use tacdiff_core::tree::dot::to_dot;
use tacdiff_core::tree::{NodeKind, TreeDef};

fn print_outline(def: &TreeDef, node: usize, depth: usize) {
    let n = &def.nodes[node];
    let detail = match &n.kind {
        NodeKind::Action { primitive, .. } if primitive != &n.label => format!(" ({primitive})"),
        _ => String::new(),
    };
    println!("{}{}{detail}", "  ".repeat(depth), n.label);
    for &c in &n.children {
        print_outline(def, c, depth + 1);
    }
}

pub fn run(file: &Path, dot: bool) -> ExitCode {
    let (mut registry, _) = crate::registry::registry();
    let def = if is_tree_file(file) {
        check_tree(file, &registry)
    } else {
        load_task(file, &[], &mut registry).map(|t| t.tree)
    };
    match def {
        Ok(def) => {
            if dot {
                print!("{}", to_dot(&def));
            } else {
                print_outline(&def, def.root, 0);
            }
            ExitCode::SUCCESS
        }
        Err(d) => report(&d),
    }
}
