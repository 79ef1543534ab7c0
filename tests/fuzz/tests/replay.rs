//! Replays every committed corpus file (`corpus/<target>/*`) through its target on stable: a
//! panic fails the test (the targets catch nothing), an input rejected with an error is fine.
//! `TACDIFF_FUZZ_TARGETS=task_yaml,dataset` replays only those targets.

use std::path::PathBuf;
use std::time::Instant;

#[test]
fn every_corpus_file_runs_through_its_target_without_panicking() {
    let corpus = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("corpus");
    let only = std::env::var("TACDIFF_FUZZ_TARGETS").ok();
    let mut total = 0;
    for (name, target) in tacdiff_fuzz::TARGETS {
        if only.as_ref().is_some_and(|o| !o.split(',').any(|t| t == *name)) {
            continue;
        }
        let dir = corpus.join(name);
        let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.is_file())
            .collect();
        files.sort();
        assert!(!files.is_empty(), "{}: no corpus files", dir.display());
        let started = Instant::now();
        let mut accepted = 0;
        for f in &files {
            let bytes = std::fs::read(f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
            eprintln!("{name}: {}", f.display());
            if target(&bytes).is_ok() {
                accepted += 1;
            }
        }
        eprintln!(
            "{name}: {} files ({accepted} accepted) in {:.2} s",
            files.len(),
            started.elapsed().as_secs_f64()
        );
        total += files.len();
    }
    assert!(total > 0);
}
