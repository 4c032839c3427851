//! Parameter validation: bad values are refused with the field and the bound named, through the
//! library and through the binary, and valid files round-trip.

mod common;

use common::{BIN, TempDir};
use re_gait::app::params::{Algorithm, ParamError, Params};
use std::process::Command;

fn yaml(section: &str, key: &str, value: &str) -> String {
    format!("re_gait:\n  ros__parameters:\n    {section}:\n      {key}: {value}\n")
}

fn bound_error(text: &str) -> (String, String, String) {
    match Params::from_yaml(text, "test.yaml") {
        Err(ParamError::Bound {
            field,
            value,
            bound,
        }) => (field, value, bound),
        other => panic!("expected a bound error for\n{text}\ngot {other:?}"),
    }
}

#[test]
fn library_names_field_and_bound() {
    let cases = [
        (
            "gait",
            "step_period_s",
            "0",
            "gait.step_period_s",
            "[0.2, 5]",
        ),
        (
            "gait",
            "step_period_s",
            ".nan",
            "gait.step_period_s",
            "finite",
        ),
        (
            "gait",
            "step_length_m",
            ".nan",
            "gait.step_length_m",
            "[0, 0.12]",
        ),
        (
            "gait",
            "step_length_m",
            "-0.01",
            "gait.step_length_m",
            "[0, 0.12]",
        ),
        (
            "gait",
            "step_height_m",
            ".inf",
            "gait.step_height_m",
            "finite",
        ),
        ("cost", "zmp_weight", "1.5", "cost.zmp_weight", "[0, 1]"),
        (
            "cost",
            "samples_per_step",
            "0",
            "cost.samples_per_step",
            "[5, 10000]",
        ),
        ("cost", "zmp_scale_m", "0", "cost.zmp_scale_m", "(0, 1]"),
        (
            "optimizer",
            "selected",
            "40",
            "optimizer.selected",
            "Q < P = 20",
        ),
        ("optimizer", "selected", "1", "optimizer.selected", "2 <= Q"),
        // The eda (the default) samples mirrored pairs: P even, Q < P/2.
        (
            "optimizer",
            "population",
            "15",
            "optimizer.population",
            "must be even for the eda",
        ),
        (
            "optimizer",
            "selected",
            "10",
            "optimizer.selected",
            "2 <= Q < P/2 = 10 for the eda",
        ),
        (
            "optimizer",
            "learning_rate",
            "0",
            "optimizer.learning_rate",
            "(0, 1]",
        ),
        ("optimizer", "threads", "0", "optimizer.threads", "[1, 64]"),
        (
            "stand",
            "pelvis_drop_m",
            "0.5",
            "stand.pelvis_drop_m",
            "[0, 0.15]",
        ),
    ];
    for (section, key, value, field, bound) in cases {
        let text = yaml(section, key, value);
        let (f, _, b) = bound_error(&text);
        assert_eq!(f, field, "for {section}.{key} = {value}");
        assert!(
            b.contains(bound),
            "{field} = {value}: bound {b:?} lacks {bound:?}"
        );
        let msg = Params::from_yaml(&text, "test.yaml")
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains(field) && msg.contains(bound),
            "message {msg:?}"
        );
    }
}

#[test]
fn library_rejects_unknown_keys_and_bad_shapes() {
    for (text, key) in [
        (yaml("gait", "step_lenght_m", "0.04"), "step_lenght_m"),
        (yaml("optimiser", "population", "40"), "optimiser"),
        (
            "re_gait:\n  ros__parameters:\n    frobnicate: 1\n".to_string(),
            "frobnicate",
        ),
        ("re_gait:\n  params: {}\n".to_string(), "params"),
        (yaml("optimizer", "algorithm", "cmaes"), "cmaes"),
    ] {
        match Params::from_yaml(&text, "bad.yaml") {
            Err(ParamError::File { path, message }) => {
                assert_eq!(path, "bad.yaml");
                assert!(
                    message.contains(key),
                    "message {message:?} does not name {key}"
                );
            }
            other => panic!("{text}: expected a file error, got {other:?}"),
        }
    }
    // Wrong types are refused, not panicked on.
    assert!(Params::from_yaml(&yaml("cost", "samples_per_step", "-3"), "x").is_err());
    assert!(Params::from_yaml(&yaml("gait", "step_period_s", "fast"), "x").is_err());
    assert!(Params::from_yaml("", "x").is_err());
    assert!(Params::from_yaml(":::", "x").is_err());
}

#[test]
fn round_trips_and_presets_validate() {
    for p in [Params::default(), Params::paper()] {
        p.validate().expect("preset validates");
        let text = p.to_yaml().expect("params serialise");
        let back = Params::from_yaml(&text, "roundtrip").expect("parses back");
        assert_eq!(back, p, "round trip of\n{text}");
    }
    // The default optimiser is the eda; the paper's is PBILc with alpha 0.01; either is named.
    assert_eq!(Params::default().optimizer.algorithm, Algorithm::Eda);
    assert_eq!(Params::paper().optimizer.algorithm, Algorithm::Pbilc);
    assert_eq!(Params::paper().optimizer.learning_rate, 0.01);
    let p = Params::from_yaml(&yaml("optimizer", "algorithm", "pbilc"), "x").unwrap();
    assert_eq!(p.optimizer.algorithm, Algorithm::Pbilc);
    assert_eq!("eda".parse::<Algorithm>(), Ok(Algorithm::Eda));
    // Partial files take the defaults for the rest.
    let p = Params::from_yaml(&yaml("gait", "step_length_m", "0.05"), "x").unwrap();
    let mut expected = Params::default();
    expected.gait.step_length_m = 0.05;
    assert_eq!(p, expected);
}

#[test]
fn checked_in_params_file_validates() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("params/robo_erectus.yaml");
    if !path.exists() {
        eprintln!("{} does not exist yet: skipped", path.display());
        return;
    }
    let p = Params::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
    p.validate().unwrap();
}

fn run_fail(args: &[&str]) -> String {
    let out = Command::new(BIN).args(args).output().expect("run re-gait");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "{args:?} succeeded");
    assert_ne!(out.status.code(), Some(101), "{args:?} panicked: {err}");
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    err
}

#[test]
fn binary_refuses_bad_values() {
    let tmp = TempDir::new("files");
    // Not created: a refused run must not write it.
    let out = tmp.join("out");
    let o = out.to_str().unwrap();
    let cases: [(&[&str], &[&str]); 7] = [
        (&["--step-period", "0"], &["gait.step_period_s", "[0.2, 5]"]),
        (&["--step-length", "NaN"], &["gait.step_length_m", "finite"]),
        (
            &["--selected", "40", "--population", "40"],
            &["optimizer.selected", "Q < P = 40"],
        ),
        (
            &["--selected", "10", "--population", "20"],
            &["optimizer.selected", "Q < P/2 = 10 for the eda"],
        ),
        (
            &["--algorithm", "cmaes"],
            &["--algorithm", "must be eda or pbilc"],
        ),
        (&["--zmp-weight", "1.5"], &["cost.zmp_weight", "[0, 1]"]),
        (
            &["--samples-per-step", "0"],
            &["cost.samples_per_step", "[5, 10000]"],
        ),
    ];
    for (extra, needles) in cases {
        let mut args = vec!["optimize"];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--quiet", "--out", o]);
        let err = run_fail(&args);
        for n in needles {
            assert!(err.contains(n), "{extra:?}: stderr lacks {n:?}: {err}");
        }
    }
    assert!(
        !out.join("gait.yaml").exists(),
        "a refused run wrote output"
    );

    // A params file with an unknown key, and one with a bad value.
    let unknown = tmp.file("unknown.yaml", &yaml("gait", "stride_m", "0.04"));
    let err = run_fail(&[
        "optimize",
        "--params",
        unknown.to_str().unwrap(),
        "--out",
        o,
    ]);
    assert!(
        err.contains("stride_m"),
        "stderr does not name the key: {err}"
    );
    let bad = tmp.file("bad.yaml", &yaml("cost", "zmp_weight", "1.5"));
    let err = run_fail(&["evaluate", "--describe", "--params", bad.to_str().unwrap()]);
    assert!(
        err.contains("cost.zmp_weight") && err.contains("[0, 1]"),
        "{err}"
    );
}
