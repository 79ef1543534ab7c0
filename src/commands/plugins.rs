//! `tacdiff plugins`.

use std::path::PathBuf;
use std::process::ExitCode;

pub fn run(json: bool, load: &[PathBuf]) -> anyhow::Result<ExitCode> {
    let (mut registry, errors) = crate::registry::registry();
    let mut load_failed = Vec::new();
    for lib in load {
        if let Err(e) = registry.load(lib) {
            load_failed.push(e);
        }
    }
    let entries = registry.entries();
    if json {
        let rows: Vec<serde_json::Value> = entries
            .iter()
            .map(|e| serde_json::json!({"name": e.name, "kind": e.kind, "api_version": e.api_version, "source": e.source, "description": e.description}))
            .collect();
        super::vocab::print(serde_json::json!({"plugins": rows}))?;
    } else {
        println!("{:<10} {:<18} {:>3}  {:<10} DESCRIPTION", "KIND", "NAME", "API", "SOURCE");
        for e in &entries {
            println!(
                "{:<10} {:<18} {:>3}  {:<10} {}",
                e.kind.as_str(),
                e.name,
                e.api_version,
                e.source,
                e.description
            );
        }
    }
    // Libraries found by discovery that fail are warnings; ones the user named are errors.
    for e in &errors {
        eprintln!("warning: {e}");
    }
    for e in &load_failed {
        eprintln!("error: {e}");
    }
    Ok(if load_failed.is_empty() { ExitCode::SUCCESS } else { ExitCode::from(1) })
}
