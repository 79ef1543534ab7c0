//! The JSON vocabulary every command prints: one document shape (an object with a
//! `schema_version` key), one shape for why a trial ended, and one name per quantity (`time_s` for
//! a trial's or episode's length in robot time, `wall_s` for wall-clock time).
//!
//! Version history: 1 = the first versioned form (`run --json` had `reason_text` beside a
//! `{kind, detail}` reason; `dataset info --json` had `duration_s` and a bare reason string;
//! `plugins`, `primitives` and `bench inference` printed bare lists).

use serde_json::{Map, Value};
use tacdiff_core::executor::EndReason;

/// Version of the JSON that `tacdiff` prints; raised whenever a key is renamed or removed.
pub const SCHEMA_VERSION: u32 = 1;

/// `{"schema_version": N, ...fields}`: a printed document. `fields` must be an object.
pub fn document(fields: Value) -> Value {
    let mut out = Map::new();
    out.insert("schema_version".into(), Value::from(SCHEMA_VERSION));
    if let Value::Object(m) = fields {
        out.extend(m);
    }
    Value::Object(out)
}

/// Prints a document, pretty.
pub fn print(fields: Value) -> anyhow::Result<()> {
    println!("{}", serde_json::to_string_pretty(&document(fields))?);
    Ok(())
}

/// Why a trial ended: `{"kind": "time_limit", "text": "time limit", "detail": null}`; `detail`
/// holds the structured part (the violation, fault or error message) when there is one.
pub fn reason(r: &EndReason) -> Value {
    let detail = serde_json::to_value(r).ok().and_then(|v| v.get("detail").cloned()).unwrap_or(Value::Null);
    serde_json::json!({"kind": r.kind(), "text": r.to_string(), "detail": detail})
}

/// The same shape from a reason's words as a dataset stores them (the reason's `Display`): the
/// kind is read back from the words, the detail is the text after the kind's prefix.
pub fn reason_from_text(text: &str) -> Value {
    let (kind, detail) = kind_of_text(text);
    serde_json::json!({"kind": kind, "text": text, "detail": detail.map(Value::from)})
}

/// The kind of a reason's `Display` text, and the words after its prefix (`unknown` for words
/// no reason prints).
fn kind_of_text(text: &str) -> (&'static str, Option<&str>) {
    const PLAIN: [(&str, &str); 4] = [
        ("success", "success"),
        ("time limit", "time_limit"),
        ("tree failed", "tree_failed"),
        ("tree ended short of the goal", "tree_ended_short"),
    ];
    const PREFIXED: [(&str, &str); 3] =
        [("safety stop: ", "safety_stop"), ("fault: ", "fault"), ("error: ", "error")];
    if let Some((_, k)) = PLAIN.iter().find(|(t, _)| *t == text) {
        return (k, None);
    }
    for (prefix, k) in PREFIXED {
        if let Some(rest) = text.strip_prefix(prefix) {
            return (k, Some(rest));
        }
    }
    ("unknown", None)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dataset_reason_reads_back_as_the_run_reason() {
        for r in [
            EndReason::Success,
            EndReason::TimeLimit,
            EndReason::TreeFailed,
            EndReason::TreeEndedShort,
            EndReason::Error(tacdiff_core::executor::ComponentError::message(
                tacdiff_core::executor::Component::Policy,
                "policy: NaN",
            )),
        ] {
            let from_run = reason(&r);
            let from_text = reason_from_text(&r.to_string());
            assert_eq!(from_text["kind"], from_run["kind"], "{r}");
            assert_eq!(from_text["text"], from_run["text"], "{r}");
            assert_eq!(from_text["detail"], from_run["detail"], "{r}");
        }
        assert_eq!(reason_from_text("gone fishing")["kind"], "unknown");
    }

    #[test]
    fn a_document_starts_with_its_version() {
        let d = document(serde_json::json!({"a": 1}));
        assert_eq!(d["schema_version"], SCHEMA_VERSION);
        assert_eq!(d["a"], 1);
    }
}
