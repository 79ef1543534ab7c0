//! The paper's own expert in the simulated insertion (doc/simulation.md): under the new physics
//! (chamfers, the Panda's joint friction, a grasp that can slip) the tuned tree inserts the
//! Cuboid, where with the same tree and seeds under the old physics (sharp edges, a
//! frictionless arm, the peg welded to the hand) it inserts nothing.

mod common;
use common::{tacdiff, text};

const OLD_PHYSICS: [&str; 8] = [
    "--set",
    "driver.params.peg_chamfer_m=0",
    "--set",
    "driver.params.hole_chamfer_m=0",
    "--set",
    "driver.params.joint_coulomb_friction=0",
    "--set",
    "driver.params.grasp_force_n=0",
];

fn successes(extra: &[&str]) -> u64 {
    let mut args = vec!["-q", "run", "trees/tasks/cuboid-expert-paper-tuned.yaml", "--trials", "8", "--json"];
    args.extend_from_slice(extra);
    let out = tacdiff(&args);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let run: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    run["successes"].as_u64().expect("successes")
}

#[test]
fn the_papers_tuned_expert_inserts_the_cuboid_under_the_new_physics_and_not_the_old() {
    let new = successes(&[]);
    let old = successes(&OLD_PHYSICS);
    println!("paper's expert (tuned), Cuboid, seeds 100000-100007: {new}/8 new physics, {old}/8 old");
    assert!(new >= 6, "the tuned paper's expert should insert under the new physics, {new}/8");
    assert_eq!(old, 0, "under the old physics the paper's expert is not expected to insert");
}
