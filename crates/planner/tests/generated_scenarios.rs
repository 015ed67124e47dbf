//! The generated scenarios' documents, pinned across languages:
//! `tests/data/generated-scenarios.json` holds, as serde writes it, the
//! document `Scenario::generated` gives for each request listed there. The
//! Python suite (tests/test_scenarios.py) reads the same file and checks that
//! `uavplan.scenarios` and the service's `GET /scenarios/{kind}` give the same
//! documents, so a field cannot change for one caller and not the others.
//!
//! After a deliberate change to a generator, rewrite the file with
//! `UAVPLAN_BLESS=1 cargo test --release --test generated_scenarios` and
//! review its diff.
use planner::scenario::Scenario;
use serde::Serialize;

const PINNED: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/data/generated-scenarios.json"
);

#[derive(Serialize)]
struct Request {
    kind: &'static str,
    seed: u64,
    objective: &'static str,
    variant: &'static str,
}

#[derive(Serialize)]
struct Pinned {
    request: Request,
    scenario: Scenario,
}

fn pinned(kind: &'static str, seed: u64, objective: &'static str, variant: &'static str) -> Pinned {
    let scenario = Scenario::generated(kind, seed, variant, objective).expect("a known request");
    Pinned {
        request: Request {
            kind,
            seed,
            objective,
            variant,
        },
        scenario,
    }
}

#[test]
fn generated_documents_are_the_pinned_ones() {
    let documents = [
        pinned("paper", 1, "length", "paper"),
        pinned("paper", 4, "energy", "paper"),
        pinned("dense", 2, "length", "paper"),
        pinned("figure9", 1, "length", "code"),
        pinned("figure10", 1, "time", "paper"),
    ];
    let text = serde_json::to_string_pretty(&documents).expect("serialisable") + "\n";
    if std::env::var_os("UAVPLAN_BLESS").is_some() {
        std::fs::write(PINNED, &text).expect("the pinned file is writable");
    }
    let on_file = std::fs::read_to_string(PINNED).expect("the pinned file");
    assert!(
        on_file == text,
        "the generators no longer give {PINNED}; if that is meant, rewrite it with UAVPLAN_BLESS=1"
    );
}
