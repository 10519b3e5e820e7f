//! The one params format: ROS 2 params YAML, read by the node by the ROS 2
//! matching rules and by the CLI from its first entry; written back whole.

use bfp_force::model::Contact;
use bfp_force::scene::{ParamValue, Params, Reader, Tier};

#[test]
fn written_params_read_back_identical() {
    let p = Params {
        contact: Contact::Free,
        pressure: 123.456789012345,
        area_modulus: 0.5,
        series_stiffness: 7.1e-3,
        tier: Tier::Table,
        piezo_joint: "stage \"z\"".into(),
        piezo_sign: -1.0,
        record: "/tmp/x.mcap".into(),
        ..Params::default()
    };
    let yaml = p.to_yaml("bfp_force_node");
    let back = Params::from_yaml(&yaml, Reader::Cli).expect("reads back");
    assert_eq!(back, p);
    let node = Params::from_yaml(
        &yaml,
        Reader::Node {
            namespace: "/",
            name: "bfp_force_node",
        },
    )
    .expect("the node reads it too");
    assert_eq!(node, p);
}

#[test]
fn node_takes_wildcard_then_its_own_entries() {
    let yaml = r#"
/**:
  ros__parameters:
    pressure: 100.0
    tier: linear
/rig1/bfp_force_node:
  ros__parameters:
    pressure: 200.0
bfp_force_node:
  ros__parameters:
    pressure: 300
other_node:
  ros__parameters:
    pressure: 400.0
"#;
    let in_ns = Params::from_yaml(
        yaml,
        Reader::Node {
            namespace: "/rig1",
            name: "bfp_force_node",
        },
    )
    .unwrap();
    assert_eq!(in_ns.pressure, 200.0);
    assert_eq!(in_ns.tier, Tier::Linear);
    let root = Params::from_yaml(
        yaml,
        Reader::Node {
            namespace: "/",
            name: "bfp_force_node",
        },
    )
    .unwrap();
    assert_eq!(
        root.pressure, 300.0,
        "bare name in the root namespace; integers are taken as doubles"
    );
    let stranger = Params::from_yaml(
        yaml,
        Reader::Node {
            namespace: "/",
            name: "someone_else",
        },
    )
    .unwrap();
    assert_eq!(stranger.pressure, 100.0);
    let cli = Params::from_yaml(yaml, Reader::Cli).unwrap();
    assert_eq!(cli.pressure, 100.0, "the CLI takes the first entry");
}

#[test]
fn bad_files_and_values_are_refused_with_a_reason() {
    let e = Params::from_yaml(
        "n:\n  ros__parameters:\n    pipette_radius: 4.0e-6\n",
        Reader::Cli,
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("pipette_radius") && e.to_string().contains("cell_radius"),
        "{e}"
    );
    let e =
        Params::from_yaml("n:\n  ros__parameters:\n    colour: red\n", Reader::Cli).unwrap_err();
    assert!(e.to_string().contains("colour"), "{e}");
    let e = Params::from_yaml("n: [1, 2", Reader::Cli).unwrap_err();
    assert!(e.to_string().contains("params file"), "{e}");
    let mut p = Params::default();
    let before = p.clone();
    let e = p
        .set("tier", ParamValue::String("fast".into()))
        .unwrap_err();
    assert!(e.to_string().contains("linear, table, exact, auto"), "{e}");
    assert!(p.set("pressure", ParamValue::Double(-5.0)).is_err());
    assert!(p.set("pressure", ParamValue::Double(f64::NAN)).is_err());
    assert!(p.set("piezo_sign", ParamValue::Double(0.5)).is_err());
    assert_eq!(p, before, "refused values change nothing");
}

/// Every file in launch_config/ is one a user can pass as it is: the params
/// files read as the node reads them, and the XML files (the launch file, the
/// lab's security policy) are well-formed XML. The policy once held `--` in a
/// comment, which XML forbids, and `bfp security create-enclave --policy`
/// refused it; the default build now sees such a file too.
#[test]
fn every_launch_config_file_reads() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("launch_config");
    let mut seen = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        match path.extension().and_then(|e| e.to_str()) {
            Some("yaml") => {
                Params::from_yaml(
                    &text,
                    Reader::Node {
                        namespace: "/",
                        name: "bfp_force_node",
                    },
                )
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            }
            Some("xml") => {
                roxmltree::Document::parse(&text)
                    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            }
            _ => panic!("{}: a file of no known kind", path.display()),
        }
        seen += 1;
    }
    assert!(seen > 0, "launch_config/ is empty");
}
