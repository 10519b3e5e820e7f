//! DDS-Security end to end (feature `security`; run inside
//! scripts/netns-run.sh, as scripts/test.sh does): keystores and enclaves
//! made by `bfp security`, the node, `bfp load` and `bfp param` secured by
//! them. Who is let in gets every estimate; a client without security or
//! with another keystore's CA gets none and gives the node none of its
//! samples (the node's recording holds its inputs); an enclave whose policy
//! denies publishing piezo/position gives none; with the lab's policy
//! (launch_config/lab_security_policy.xml) the operator sets a parameter
//! and reads it back, while the viewer, and an enclave allowed
//! get_parameters but denied set_parameters, cannot change it (the node's
//! recording holds the operator's change only); `bfp param` against an
//! unsecured node; a tampered or expired certificate, or Enforce without
//! the enclave, keeps the node from starting with one line naming the
//! file. Payload protection delivers samples of every length, and a peer
//! with an expired certificate is shut out (the two vendored RustDDS
//! fixes). Each test has a ROS_DOMAIN_ID of its own (100-111).
#![cfg(feature = "security")]

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

use bfp_force::record::Bag;

const NODE: &str = env!("CARGO_BIN_EXE_bfp_force_node");
const BFP: &str = env!("CARGO_BIN_EXE_bfp");

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("bfp-security-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn bfp(args: &[&str]) {
    let out = Command::new(BFP).args(args).output().unwrap();
    assert!(
        out.status.success(),
        "bfp {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A keystore with the given enclaves (default permissions).
fn keystore(dir: &Path, enclaves: &[&str]) -> PathBuf {
    let ks = dir.join("keystore");
    bfp(&["security", "create-keystore", ks.to_str().unwrap()]);
    for e in enclaves {
        bfp(&["security", "create-enclave", ks.to_str().unwrap(), e]);
    }
    ks
}

fn secured(cmd: &mut Command, domain: u16, keystore: Option<&Path>) {
    cmd.env("ROS_DOMAIN_ID", domain.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env_remove("ROS_SECURITY_ENCLAVE_OVERRIDE");
    match keystore {
        Some(ks) => {
            cmd.env("ROS_SECURITY_ENABLE", "true")
                .env("ROS_SECURITY_STRATEGY", "Enforce")
                .env("ROS_SECURITY_KEYSTORE", ks);
        }
        None => {
            cmd.env_remove("ROS_SECURITY_ENABLE")
                .env_remove("ROS_SECURITY_KEYSTORE");
        }
    }
}

/// The node, secured by `keystore` (None: unsecured), recording to
/// `record`; returned once it printed its ready line.
fn start_node(domain: u16, keystore: Option<&Path>, record: &Path) -> Child {
    let mut cmd = Command::new(NODE);
    cmd.args(["--record", record.to_str().unwrap()])
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    secured(&mut cmd, domain, keystore);
    let mut child = cmd.spawn().unwrap();
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if line.contains("bfp_force_node: ready") {
                let _ = tx.send(());
            }
        }
    });
    if rx.recv_timeout(Duration::from_secs(30)).is_err() {
        let _ = child.kill();
        panic!("the node did not get ready within 30 s");
    }
    child
}

/// Stops the node with SIGINT (the recording is finished first).
fn stop(mut node: Child) {
    unsafe { libc::kill(node.id() as i32, libc::SIGINT) };
    let status = node.wait().unwrap();
    assert!(status.success(), "the node ended with {status}");
}

/// `bfp ARGS` with `--enclave`, if given, secured as `keystore` says:
/// (exit status, stdout, stderr).
fn bfp_as(
    domain: u16,
    keystore: Option<&Path>,
    enclave: Option<&str>,
    args: &[&str],
) -> (Option<i32>, String, String) {
    let mut cmd = Command::new(BFP);
    cmd.args(args);
    if let Some(e) = enclave {
        cmd.args(["--enclave", e]);
    }
    secured(&mut cmd, domain, keystore);
    let out = cmd.output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// `bfp load` for `seconds` at `rate` Hz: (exit success, stdout, stderr).
fn load(
    domain: u16,
    keystore: Option<&Path>,
    enclave: Option<&str>,
    rate: f64,
    seconds: f64,
) -> (bool, String, String) {
    let (rate, seconds) = (rate.to_string(), seconds.to_string());
    let args = ["load", "--json", "--rate", &rate, "--seconds", &seconds];
    let (code, out, err) = bfp_as(domain, keystore, enclave, &args);
    (code == Some(0), out, err)
}

fn piezo_samples_recorded(record: &Path) -> usize {
    Bag::read(record)
        .unwrap()
        .messages
        .iter()
        .filter(|m| m.topic == "/piezo/position")
        .count()
}

#[test]
fn one_keystore_every_estimate_arrives() {
    let dir = scratch("one-keystore");
    let ks = keystore(&dir, &["/bfp_force_node", "/bfp_load"]);
    let record = dir.join("node.mcap");
    let node = start_node(100, Some(&ks), &record);
    let (ok, out, err) = load(100, Some(&ks), None, 500.0, 3.0);
    stop(node);
    assert!(ok, "bfp load: {err}{out}");
    let report: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(report["sent"].as_u64(), Some(1500), "{report}");
    assert_eq!(report["received"], report["sent"], "{report}");
    assert_eq!(report["valid"], report["sent"], "{report}");
    // The probes before the run and the run's samples, all taken.
    assert!(piezo_samples_recorded(&record) >= 1500);
}

#[test]
fn unsecured_and_foreign_ca_clients_get_nothing_and_give_nothing() {
    let dir = scratch("outsiders");
    let ks = keystore(&dir, &["/bfp_force_node"]);
    let other = keystore(&dir.join("other"), &["/bfp_load"]);
    let record = dir.join("node.mcap");
    let node = start_node(101, Some(&ks), &record);
    let (ok_plain, out_plain, err_plain) = load(101, None, None, 200.0, 1.0);
    let (ok_other, out_other, err_other) = load(101, Some(&other), None, 200.0, 1.0);
    stop(node);
    for (who, ok, out, err) in [
        ("without security", ok_plain, &out_plain, &err_plain),
        ("with another CA", ok_other, &out_other, &err_other),
    ] {
        assert!(!ok, "bfp load {who} got estimates: {out}");
        assert!(
            out.contains("no node answered") || err.contains("no node answered"),
            "bfp load {who}: {out}{err}"
        );
    }
    assert_eq!(piezo_samples_recorded(&record), 0);
}

#[test]
fn an_enclave_denied_piezo_position_is_never_estimated() {
    let dir = scratch("deny-piezo");
    let ks = keystore(&dir, &["/bfp_force_node"]);
    let policy = dir.join("policy.xml");
    std::fs::write(
        &policy,
        r#"<policy version="0.2.0"><enclaves><enclave path="/bfp_load"><profiles>
  <profile ns="/" node="bfp_load">
    <topics publish="DENY"><topic>piezo/position</topic></topics>
    <topics publish="ALLOW" subscribe="ALLOW"><topic>*</topic></topics>
  </profile></profiles></enclave></enclaves></policy>"#,
    )
    .unwrap();
    bfp(&[
        "security",
        "create-enclave",
        ks.to_str().unwrap(),
        "/bfp_load",
        "--policy",
        policy.to_str().unwrap(),
    ]);
    let permissions =
        std::fs::read_to_string(ks.join("enclaves/bfp_load/permissions.xml")).unwrap();
    assert!(
        permissions.contains("<topic>rt/piezo/position</topic>"),
        "{permissions}"
    );
    let record = dir.join("node.mcap");
    let node = start_node(102, Some(&ks), &record);
    let (ok, out, err) = load(102, Some(&ks), None, 200.0, 1.0);
    stop(node);
    assert!(!ok, "bfp load with piezo/position denied: {out}");
    assert!(
        err.contains("security") || out.contains("security"),
        "the refusal names security: {out}{err}"
    );
    assert_eq!(piezo_samples_recorded(&record), 0);
}

/// `bfp param ARGS` (`get ...` or `set ...`) with `--enclave`, if given:
/// (exit status, stdout, stderr).
fn param(
    domain: u16,
    keystore: Option<&Path>,
    enclave: Option<&str>,
    args: &[&str],
) -> (Option<i32>, String, String) {
    let args: Vec<&str> = std::iter::once("param")
        .chain(args.iter().copied())
        .collect();
    bfp_as(domain, keystore, enclave, &args)
}

/// `bfp param get NAME --json`: its whole outcome, for [`value_of`].
fn param_get(
    domain: u16,
    keystore: Option<&Path>,
    enclave: Option<&str>,
    name: &str,
) -> (Option<i32>, String, String) {
    param(domain, keystore, enclave, &["get", name, "--json"])
}

/// The value of `name` in the outcome of [`param_get`], which must have
/// succeeded (asserted after the node is stopped, so that a failure does
/// not leave it running).
fn value_of(got: &(Option<i32>, String, String), name: &str) -> f64 {
    let (code, out, err) = got;
    assert_eq!(*code, Some(0), "bfp param get {name}: {err}{out}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    v["values"][name]
        .as_f64()
        .unwrap_or_else(|| panic!("{name} is no number: {v}"))
}

/// The values of `name` in the `/parameter_events` the node recorded.
fn recorded_changes(record: &Path, name: &str) -> Vec<f64> {
    use bfp_force::ros::msgs::{from_cdr, ParameterEvent};
    Bag::read(record)
        .unwrap()
        .messages
        .iter()
        .filter(|m| m.topic == "/parameter_events")
        .flat_map(|m| {
            from_cdr::<ParameterEvent>(&m.data)
                .unwrap()
                .changed_parameters
        })
        .filter(|p| p.name == name)
        .map(|p| p.value.double_value)
        .collect()
}

const LAB_POLICY: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/launch_config/lab_security_policy.xml"
);

#[test]
fn an_enclave_denied_set_parameters_cannot_change_a_parameter() {
    let dir = scratch("deny-set-parameters");
    let ks = keystore(&dir, &[]);
    let ks_arg = ks.to_str().unwrap();
    for e in ["/bfp_force_node", "/lab/operator", "/lab/viewer"] {
        bfp(&[
            "security",
            "create-enclave",
            ks_arg,
            e,
            "--policy",
            LAB_POLICY,
        ]);
    }
    // A reader: get_parameters allowed, set_parameters denied by name.
    let policy = dir.join("reader.xml");
    std::fs::write(
        &policy,
        r#"<policy version="0.2.0"><enclaves><enclave path="/lab/reader"><profiles>
  <profile ns="/" node="reader">
    <services request="DENY"><service>/bfp_force_node/set_parameters</service></services>
    <services request="ALLOW">
      <service>/bfp_force_node/get_parameters</service>
      <service>/bfp_force_node/set_parameters</service>
    </services>
    <topics publish="ALLOW"><topic>/rosout</topic><topic>/parameter_events</topic></topics>
  </profile></profiles></enclave></enclaves></policy>"#,
    )
    .unwrap();
    let policy_arg = policy.to_str().unwrap();
    bfp(&[
        "security",
        "create-enclave",
        ks_arg,
        "/lab/reader",
        "--policy",
        policy_arg,
    ]);
    let permissions =
        |e: &str| std::fs::read_to_string(ks.join(format!("enclaves{e}/permissions.xml"))).unwrap();
    let set_request = "rq/bfp_force_node/set_parametersRequest";
    assert!(permissions("/lab/operator").contains(set_request));
    assert!(!permissions("/lab/viewer").contains(set_request));
    let reader = permissions("/lab/reader");
    let deny = &reader[reader.find("<deny_rule>").unwrap()..reader.find("</deny_rule>").unwrap()];
    assert!(deny.contains(set_request), "{reader}");

    let record = dir.join("node.mcap");
    let node = start_node(106, Some(&ks), &record);
    let operator = Some("/lab/operator");
    let set_by_operator = param(106, Some(&ks), operator, &["set", "piezo_zero=1.5e-7"]);
    let read_by_operator = param_get(106, Some(&ks), operator, "piezo_zero");
    let viewer = param(
        106,
        Some(&ks),
        Some("/lab/viewer"),
        &["set", "piezo_zero=2.5e-7"],
    );
    let read_by_reader = param_get(106, Some(&ks), Some("/lab/reader"), "piezo_zero");
    let reader_set = param(
        106,
        Some(&ks),
        Some("/lab/reader"),
        &["set", "piezo_zero=3.5e-7"],
    );
    let read_after = param_get(106, Some(&ks), operator, "piezo_zero");
    stop(node);

    let (code, out, err) = set_by_operator;
    assert_eq!(code, Some(0), "the operator's set: {err}{out}");
    assert_eq!(out.trim(), "piezo_zero: 1.5e-7");
    assert_eq!(value_of(&read_by_operator, "piezo_zero"), 1.5e-7);
    assert_eq!(value_of(&read_by_reader, "piezo_zero"), 1.5e-7);
    for (who, (code, out, err)) in [("viewer", viewer), ("reader", reader_set)] {
        assert_eq!(code, Some(2), "the {who}'s set: {err}{out}");
        assert!(
            err.contains("DDS-Security")
                && err.contains("may not call /bfp_force_node/set_parameters"),
            "the {who}'s refusal names security and the service: {err}"
        );
        assert_eq!(err.lines().count(), 1, "one line: {err}");
    }
    assert_eq!(
        value_of(&read_after, "piezo_zero"),
        1.5e-7,
        "the operator's value stands"
    );
    assert_eq!(recorded_changes(&record, "piezo_zero"), [1.5e-7]);
}

#[test]
fn bfp_param_gets_and_sets_on_an_unsecured_node() {
    let dir = scratch("param-unsecured");
    let record = dir.join("node.mcap");
    let node = start_node(107, None, &record);
    let set = param(
        107,
        None,
        None,
        &["set", "pressure_offset=5", "piezo_joint=123"],
    );
    let (_, got, _) = param(
        107,
        None,
        None,
        &["get", "pressure_offset", "piezo_joint", "--json"],
    );
    let text = param(107, None, None, &["get", "pressure_offset", "piezo_joint"]);
    let refused = param(107, None, None, &["set", "pressure=-5", "--json"]);
    let pressure = param_get(107, None, None, "pressure");
    let unknown = param(107, None, None, &["get", "pressure", "nope"]);
    let absent = param(
        107,
        None,
        None,
        &["get", "pressure", "--node", "/absent", "--timeout", "1"],
    );
    stop(node);

    assert_eq!(set.0, Some(0), "{set:?}");
    // An integer for a double parameter is sent as a double, a number for
    // a string parameter as the text.
    let got: serde_json::Value = serde_json::from_str(got.trim()).unwrap();
    assert!(got["values"]["pressure_offset"].is_f64(), "{got}");
    assert_eq!(got["values"]["pressure_offset"].as_f64(), Some(5.0));
    assert_eq!(got["values"]["piezo_joint"], "123");
    assert_eq!(got["node"], "/bfp_force_node");
    assert_eq!(
        text.1, "pressure_offset: 5.0\npiezo_joint: '123'\n",
        "{text:?}"
    );
    // A value the node refuses: its reason, exit 1, nothing changed.
    let (code, out, err) = refused;
    assert_eq!(code, Some(1), "{err}{out}");
    assert!(err.contains("outside its range"), "{err}");
    let r: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(r["results"][0]["successful"], false, "{r}");
    assert!(r["results"][0]["reason"]
        .as_str()
        .unwrap()
        .contains("outside its range"));
    assert_eq!(
        value_of(&pressure, "pressure"),
        bfp_force::scene::Params::default().pressure
    );
    // A name the node does not have: the others printed, exit 1.
    let (code, out, err) = unknown;
    assert_eq!(code, Some(1), "{err}{out}");
    assert!(
        out.starts_with("pressure: ") && err.contains("no parameter nope"),
        "{out}{err}"
    );
    // No such node: exit 2, one line naming the service.
    let (code, _, err) = absent;
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("/absent/get_parameters") && err.lines().count() == 1,
        "{err}"
    );
    assert_eq!(recorded_changes(&record, "pressure_offset"), [5.0]);
}

/// The node started with `keystore` under Enforce: its exit status and
/// stderr (it must refuse before opening DDS).
fn refused_start(domain: u16, keystore: &Path, enclave: Option<&str>) -> (bool, String) {
    let mut cmd = Command::new(NODE);
    if let Some(e) = enclave {
        cmd.args(["--ros-args", "--enclave", e]);
    }
    secured(&mut cmd, domain, Some(keystore));
    cmd.stdin(Stdio::null());
    let mut child = cmd
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (tx, rx) = mpsc::channel();
    let stderr = child.stderr.take().unwrap();
    std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut BufReader::new(stderr), &mut s);
        let _ = tx.send(s);
    });
    let err = rx
        .recv_timeout(Duration::from_secs(20))
        .unwrap_or_else(|_| {
            let _ = child.kill();
            panic!("the node did not refuse within 20 s")
        });
    (child.wait().unwrap().success(), err)
}

fn one_line_naming(err: &str, file: &str) {
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "one line: {err}");
    assert!(lines[0].contains(file), "names {file}: {err}");
}

#[test]
fn enforce_without_the_enclave_refuses_naming_it() {
    let dir = scratch("no-enclave");
    let ks = keystore(&dir, &["/bfp_force_node"]);
    let (ok, err) = refused_start(103, &ks, Some("/lab/absent"));
    assert!(!ok);
    one_line_naming(&err, "enclaves/lab/absent");
    std::fs::remove_file(ks.join("enclaves/bfp_force_node/permissions.p7s")).unwrap();
    let (ok, err) = refused_start(103, &ks, None);
    assert!(!ok);
    one_line_naming(&err, "bfp_force_node/permissions.p7s");
}

#[test]
fn a_tampered_certificate_refuses_naming_it() {
    use openssl::x509::X509;
    let dir = scratch("tampered");
    let ks = keystore(&dir, &["/bfp_force_node"]);
    let cert_path = ks.join("enclaves/bfp_force_node/cert.pem");
    let mut der = X509::from_pem(&std::fs::read(&cert_path).unwrap())
        .unwrap()
        .to_der()
        .unwrap();
    // The subject's name changed by one letter: the CA's signature no
    // longer covers it.
    let at = der
        .windows(b"/bfp_force_node".len())
        .rposition(|w| w == b"/bfp_force_node")
        .unwrap();
    der[at + 1] = b'c';
    let forged = X509::from_der(&der).unwrap();
    std::fs::write(&cert_path, forged.to_pem().unwrap()).unwrap();
    let (ok, err) = refused_start(104, &ks, None);
    assert!(!ok);
    one_line_naming(&err, "cert.pem");
    assert!(err.contains("signature"), "{err}");
}

#[test]
fn an_expired_certificate_refuses_naming_it() {
    let dir = scratch("expired");
    let ks = keystore(&dir, &["/bfp_force_node"]);
    expire(&ks, "/bfp_force_node");
    let (ok, err) = refused_start(105, &ks, None);
    assert!(!ok);
    one_line_naming(&err, "cert.pem");
    assert!(err.contains("expired"), "{err}");
}

/// A participant of `enclave`, built with RustDDS itself: no check of the
/// enclave's files by this crate first, as another lab tool would build it.
fn dds_participant(domain: u16, ks: &Path, enclave: &str) -> rustdds::DomainParticipant {
    rustdds::DomainParticipantBuilder::new(domain)
        .with_only_networks([std::net::Ipv4Addr::LOCALHOST])
        .builtin_security(
            rustdds::DomainParticipantSecurityConfigFiles::with_ros_default_names(
                bfp_force::ros::security::enclave_dir(ks, enclave),
                String::new(),
            ),
        )
        .build()
        .unwrap()
}

type BytesWriter = rustdds::no_key::DataWriter<Vec<u8>, rustdds::CDRSerializerAdapter<Vec<u8>>>;
type BytesReader = rustdds::no_key::DataReader<Vec<u8>, rustdds::CDRDeserializerAdapter<Vec<u8>>>;

/// A writer and a reader of byte sequences on `rt/bytes_check`, best
/// effort, so that a sample that cannot be decoded is only lost: a reliable
/// reader would hold every later sample back behind it.
fn bytes_endpoints(dp: &rustdds::DomainParticipant) -> (BytesWriter, BytesReader) {
    use rustdds::policy::{History, Reliability};
    let qos = rustdds::QosPolicyBuilder::new()
        .reliability(Reliability::BestEffort)
        .history(History::KeepLast { depth: 16 })
        .build();
    let topic = dp
        .create_topic(
            "rt/bytes_check".into(),
            "bytes".into(),
            &qos,
            rustdds::TopicKind::NoKey,
        )
        .unwrap();
    let writer = dp
        .create_publisher(&qos)
        .unwrap()
        .create_datawriter_no_key_cdr::<Vec<u8>>(&topic, None)
        .unwrap();
    let reader = dp
        .create_subscriber(&qos)
        .unwrap()
        .create_datareader_no_key_cdr::<Vec<u8>>(&topic, None)
        .unwrap();
    (writer, reader)
}

fn take_all(reader: &mut BytesReader) -> Vec<Vec<u8>> {
    let mut got = Vec::new();
    while let Ok(Some(sample)) = reader.take_next_sample() {
        got.push(sample.into_value());
    }
    got
}

/// Payload protection delivers a sample whatever its length: a DATA
/// submessage pads its payload to a multiple of 4 octets, and RustDDS
/// 0.15.1 took the padded payload's last octets as the CryptoFooter, so
/// that only lengths needing no padding arrived (the fix is in
/// vendor/rustdds, vendor/README.md). Two participants of one keystore in
/// this process, a byte sequence of every length 0..=8 (CDR: 8 octets and
/// L, so every padding 0-3 occurs twice), under `data_protection_kind`
/// `kind`: ENCRYPT (sros2's, which `bfp security` writes) or SIGN (the
/// governance re-signed by the keystore's CA).
fn payload_protection_delivers_every_length(domain: u16, kind: &str) {
    use std::collections::BTreeSet;

    let dir = scratch(&format!("padding-{kind}"));
    let ks = keystore(&dir, &["/pad_writer", "/pad_reader"]);
    let governance_xml = ks.join("enclaves/governance.xml");
    let governance = std::fs::read_to_string(&governance_xml).unwrap();
    let written = "<data_protection_kind>ENCRYPT</data_protection_kind>";
    assert!(
        governance.contains(written),
        "the keystore's governance should encrypt payloads"
    );
    if kind != "ENCRYPT" {
        use openssl::pkey::PKey;
        use openssl::x509::X509;
        let governance = governance.replace(
            written,
            &format!("<data_protection_kind>{kind}</data_protection_kind>"),
        );
        let ca = X509::from_pem(&std::fs::read(ks.join("public/ca.cert.pem")).unwrap()).unwrap();
        let ca_key =
            PKey::private_key_from_pem(&std::fs::read(ks.join("private/ca.key.pem")).unwrap())
                .unwrap();
        let signed = bfp_force::tools::keystore::sign(governance.as_bytes(), &ca, &ca_key).unwrap();
        std::fs::write(&governance_xml, &governance).unwrap();
        // The enclaves' governance.p7s are links to this one.
        std::fs::write(ks.join("enclaves/governance.p7s"), signed).unwrap();
    }
    let writer_dp = dds_participant(domain, &ks, "/pad_writer");
    let reader_dp = dds_participant(domain, &ks, "/pad_reader");
    let (writer, _) = bytes_endpoints(&writer_dp);
    let (_, mut reader) = bytes_endpoints(&reader_dp);

    let lengths: BTreeSet<usize> = (0..=8).collect();
    let mut received = BTreeSet::new();
    let start = std::time::Instant::now();
    while received != lengths && start.elapsed() < Duration::from_secs(30) {
        // Written again each round: the first rounds may go out before the
        // participants have authenticated and exchanged keys.
        for &len in lengths.difference(&received.clone()) {
            let _ = writer.write(vec![0xA5; len], None);
        }
        std::thread::sleep(Duration::from_millis(100));
        for value in take_all(&mut reader) {
            assert!(value.iter().all(|b| *b == 0xA5), "a sample arrived altered");
            received.insert(value.len());
        }
    }
    assert_eq!(
        received, lengths,
        "{kind}-protected payloads of these lengths arrived (of 0..=8)"
    );
}

#[test]
fn payload_protection_delivers_samples_of_every_length() {
    payload_protection_delivers_every_length(108, "ENCRYPT");
}

#[test]
fn payload_signing_delivers_samples_of_every_length() {
    payload_protection_delivers_every_length(111, "SIGN");
}

/// A peer whose certificate has expired, though signed by the keystore's
/// CA, is not authenticated: nothing it writes arrives, and it reads
/// nothing. RustDDS 0.15.1 checked only the signature of a remote
/// certificate (the fix is in vendor/rustdds). The peer is built with
/// RustDDS directly, so this crate's own start-up check of its files does
/// not stop it first. Two valid participants in the same run show that
/// the topic works.
#[test]
fn a_peer_with_an_expired_certificate_is_not_authenticated() {
    const DOMAIN: u16 = 110;
    let dir = scratch("expired-peer");
    let ks = keystore(&dir, &["/valid_a", "/valid_b", "/expired"]);
    expire(&ks, "/expired");
    let a = dds_participant(DOMAIN, &ks, "/valid_a");
    let b = dds_participant(DOMAIN, &ks, "/valid_b");
    let old = dds_participant(DOMAIN, &ks, "/expired");
    let (a_writer, _) = bytes_endpoints(&a);
    let (_, mut b_reader) = bytes_endpoints(&b);
    let (old_writer, mut old_reader) = bytes_endpoints(&old);

    let (from_a, from_old) = (vec![1u8; 5], vec![2u8; 5]);
    let (mut b_got, mut old_got) = (Vec::new(), Vec::new());
    let start = std::time::Instant::now();
    let mut a_seen: Option<std::time::Instant> = None;
    // Until 3 s after the valid pair's first sample (30 s at most).
    while start.elapsed() < Duration::from_secs(30)
        && a_seen.is_none_or(|t| t.elapsed() < Duration::from_secs(3))
    {
        let _ = a_writer.write(from_a.clone(), None);
        let _ = old_writer.write(from_old.clone(), None);
        std::thread::sleep(Duration::from_millis(100));
        b_got.extend(take_all(&mut b_reader));
        old_got.extend(take_all(&mut old_reader));
        if a_seen.is_none() && b_got.contains(&from_a) {
            a_seen = Some(std::time::Instant::now());
        }
    }
    assert!(
        a_seen.is_some(),
        "the two valid participants exchanged nothing in 30 s"
    );
    assert!(
        !b_got.contains(&from_old),
        "a sample of the expired peer arrived"
    );
    assert!(
        old_got.is_empty(),
        "the expired peer read {} samples",
        old_got.len()
    );
}

/// Replaces `enclave`'s certificate with one valid for a day thirty days
/// ago, signed by the keystore's own CA with the enclave's own key.
fn expire(ks: &Path, enclave: &str) {
    use openssl::pkey::PKey;
    use openssl::x509::X509;
    let dir = bfp_force::ros::security::enclave_dir(ks, enclave);
    let ca = X509::from_pem(&std::fs::read(ks.join("public/ca.cert.pem")).unwrap()).unwrap();
    let ca_key =
        PKey::private_key_from_pem(&std::fs::read(ks.join("private/ca.key.pem")).unwrap()).unwrap();
    let key = PKey::private_key_from_pem(&std::fs::read(dir.join("key.pem")).unwrap()).unwrap();
    let old =
        bfp_force::tools::keystore::certificate(enclave, &key, Some((&ca, &ca_key)), false, -30, 1)
            .unwrap();
    std::fs::write(dir.join("cert.pem"), old.to_pem().unwrap()).unwrap();
}
