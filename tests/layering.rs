//! The layers of `src/lib.rs` depend one way only: the model on nothing of
//! the crate's outer layers, the MCAP layer (`src/record/`) on nothing of
//! the ROS layer (`src/ros/` records through it, never the other way), the
//! node (`src/ros/`) on nothing of the tools around it or the command line,
//! and so on up the list of `src/lib.rs`.

use std::path::{Path, PathBuf};

fn sources(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(sources(&p));
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
    out
}

/// Lines of the files under `dir` that name one of `modules` as `crate::M`.
fn uses(dir: &str, modules: &[&str]) -> Vec<String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
    let files = if root.is_dir() {
        sources(&root)
    } else {
        vec![root]
    };
    let mut found = Vec::new();
    for file in files {
        let text = std::fs::read_to_string(&file).unwrap();
        for (i, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            for m in modules {
                if code.contains(&format!("crate::{m}")) {
                    found.push(format!("{}:{}: {}", file.display(), i + 1, line.trim()));
                }
            }
        }
    }
    found
}

#[test]
fn the_mcap_layer_does_not_import_the_ros_layer() {
    let found = uses("src/record", &["ros"]);
    assert!(
        found.is_empty(),
        "src/record uses crate::ros:\n{}",
        found.join("\n")
    );
}

#[test]
fn the_model_imports_no_outer_layer() {
    let found = uses(
        "src/model",
        &["ros", "record", "scene", "tiers", "plot", "curve", "bench"],
    );
    assert!(
        found.is_empty(),
        "src/model uses an outer layer:\n{}",
        found.join("\n")
    );
}

/// The layers of `src/lib.rs`, lowest first; a module may use its own layer
/// and those beneath it, never one above.
const LAYERS: &[&[&str]] = &[
    &["model", "noise", "events"],
    &["scene"],
    &["uncertainty"],
    &["tiers"],
    &["curve", "bench", "fit", "kinetics"],
    &["record"],
    &["ros"],
    &["tools"],
    &["plot"],
    &["cli"],
];

fn path_of(module: &str) -> String {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("src")
        .join(module);
    if dir.is_dir() {
        format!("src/{module}")
    } else {
        format!("src/{module}.rs")
    }
}

#[test]
fn every_layer_imports_only_itself_and_the_layers_beneath() {
    let mut found = Vec::new();
    for (i, layer) in LAYERS.iter().enumerate() {
        let above: Vec<&str> = LAYERS[i + 1..]
            .iter()
            .flat_map(|l| l.iter().copied())
            .collect();
        for module in *layer {
            found.extend(uses(&path_of(module), &above));
        }
    }
    assert!(
        found.is_empty(),
        "a layer uses one above it:\n{}",
        found.join("\n")
    );
}

#[test]
fn every_library_module_is_in_a_layer() {
    let lib =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("src/lib.rs")).unwrap();
    let declared: Vec<&str> = lib
        .lines()
        .filter_map(|l| l.trim().strip_prefix("pub mod "))
        .map(|m| m.trim_end_matches(';'))
        .collect();
    assert!(declared.len() >= 12, "src/lib.rs declares {declared:?}");
    for m in &declared {
        assert!(
            LAYERS.iter().any(|l| l.contains(m)),
            "src/lib.rs declares `{m}`, which no layer of this test holds"
        );
    }
}
