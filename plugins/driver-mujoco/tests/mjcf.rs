//! The generated MJCF is the same model as the one the golden files in `tests/data/mjcf/` hold
//! (the scenes of every object in `trees/objects/`, with and without a chamfered tip and joint
//! friction): the same elements, attributes and comments in the same order; whitespace between
//! elements and the way an empty element is written do not count.
//!
//! `TACDIFF_BLESS_MJCF=1 cargo test -p tacdiff-driver-mujoco --test mjcf` rewrites the golden files
//! (only when the generator is meant to change the model).

use quick_xml::events::Event;
use std::path::{Path, PathBuf};
use tacdiff_core::spatial::Pose;
use tacdiff_driver_mujoco::scene::{SceneOptions, scene_xml_with};
use tacdiff_driver_mujoco::{ObjectSpec, Profile};

/// One element: name, attributes in written order, comments and children.
#[derive(Debug, PartialEq)]
enum Node {
    Element { name: String, attrs: Vec<(String, String)>, children: Vec<Node> },
    Comment(String),
    Text(String),
}

fn element(e: &quick_xml::events::BytesStart<'_>) -> Node {
    let attrs = e
        .attributes()
        .map(|a| {
            let a = a.expect("attribute");
            let v = a.unescape_value().expect("attribute value").into_owned();
            (String::from_utf8_lossy(a.key.as_ref()).into_owned(), v)
        })
        .collect();
    Node::Element {
        name: String::from_utf8_lossy(e.name().as_ref()).into_owned(),
        attrs,
        children: Vec::new(),
    }
}

fn parse(xml: &str) -> Vec<Node> {
    let mut reader = quick_xml::Reader::from_str(xml);
    let mut stack: Vec<Node> =
        vec![Node::Element { name: String::new(), attrs: Vec::new(), children: Vec::new() }];
    let push = |stack: &mut Vec<Node>, n: Node| match stack.last_mut() {
        Some(Node::Element { children, .. }) => children.push(n),
        _ => panic!("no open element"),
    };
    loop {
        match reader.read_event().expect("well-formed XML") {
            Event::Start(e) => stack.push(element(&e)),
            Event::Empty(e) => push(&mut stack, element(&e)),
            Event::End(_) => {
                let n = stack.pop().expect("balanced");
                push(&mut stack, n);
            }
            Event::Comment(c) => {
                push(&mut stack, Node::Comment(String::from_utf8_lossy(&c).trim().to_string()))
            }
            Event::Text(t) => {
                let s = String::from_utf8_lossy(&t).trim().to_string();
                if !s.is_empty() {
                    push(&mut stack, Node::Text(s));
                }
            }
            Event::Eof => break,
            other => panic!("unexpected XML event {other:?}"),
        }
    }
    match stack.pop() {
        Some(Node::Element { children, .. }) if stack.is_empty() => children,
        _ => panic!("unbalanced XML"),
    }
}

fn elements(nodes: &[Node]) -> usize {
    nodes
        .iter()
        .map(|n| if let Node::Element { children, .. } = n { 1 + elements(children) } else { 0 })
        .sum()
}

fn objects() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../trees/objects");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("trees/objects")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "yaml"))
        .collect();
    v.sort();
    v
}

#[test]
fn every_object_scene_is_the_golden_model() {
    let bless = std::env::var_os("TACDIFF_BLESS_MJCF").is_some();
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/mjcf");
    let hole = Pose::from_parts(
        nalgebra::Translation3::new(0.52, -0.03, 0.11),
        nalgebra::UnitQuaternion::from_euler_angles(0.01, -0.02, 0.3),
    );
    let q = [0.1, -0.4, 0.05, -2.2, 0.02, 1.9, 0.8];
    let mut compared = 0;
    for path in objects() {
        let base = ObjectSpec::from_file(&path).expect("object");
        let stem = path.file_stem().and_then(|s| s.to_str()).expect("name").to_string();
        // Chamfers exist for box, cylinder and prism profiles (not the key).
        let chamfer = if matches!(base.profile, Profile::Key { .. }) { 0.0 } else { 0.001 };
        let chamfered = ObjectSpec { peg_chamfer_m: chamfer, hole_chamfer_m: chamfer, ..base.clone() };
        let cases = [
            (format!("{stem}.xml"), base.clone(), Some(&q), SceneOptions::default()),
            (
                format!("{stem}-chamfer-friction.xml"),
                chamfered,
                None,
                SceneOptions { joint_friction_scale: 0.5, ..SceneOptions::default() },
            ),
        ];
        for (name, obj, start, opts) in cases {
            let xml = scene_xml_with(&obj, &hole, start, &opts);
            let file = golden.join(&name);
            if bless {
                std::fs::write(&file, &xml).expect("write golden");
                continue;
            }
            let want = std::fs::read_to_string(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
            let got = parse(&xml);
            assert!(elements(&got) > 40, "{name}: only {} elements parsed", elements(&got));
            assert_eq!(got, parse(&want), "{name}: the generated model differs from the golden file");
            compared += 1;
        }
    }
    assert!(bless || compared >= 12, "compared {compared} scenes");
}
