//! The layers of `src/lib.rs` depend one way only: the model on nothing of
//! the crate's outer layers, the MCAP layer (`src/record/`) on nothing of
//! the ROS layer (`src/ros/` records through it, never the other way).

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
    let mut found = Vec::new();
    for file in sources(&root) {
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
