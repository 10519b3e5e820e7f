//! The Rust message structs of `bfp_force::ros::msgs` stay in step with the
//! `.msg`/`.srv` files: field names, types and order, constants, and the CDR
//! bytes the RustDDS serializer produces for them (walked independently here
//! from the parsed `.msg` text).
#![cfg(feature = "ros")]

use std::path::{Path, PathBuf};

use bfp_force::ros::msgs::*;
use serde::Serialize;
use serde_json::{json, Value};

// ------------------------------------------------------------------ a small .msg parser

#[derive(Debug, Clone, PartialEq, Eq)]
struct ParsedField {
    name: String,
    ty: String,
}

#[derive(Debug, Clone, PartialEq, Eq)]
struct ParsedConstant {
    ty: String,
    name: String,
    value: String,
}

#[derive(Debug, Default, Clone, PartialEq, Eq)]
struct Parsed {
    fields: Vec<ParsedField>,
    constants: Vec<ParsedConstant>,
}

/// Parses `.msg` text: `TYPE NAME`, `TYPE NAME DEFAULT`, `TYPE NAME=VALUE`
/// (a constant), `#` comments (no `#` inside string constants here).
fn parse_msg(text: &str) -> Parsed {
    let mut out = Parsed::default();
    for raw in text.lines() {
        let line = raw.split('#').next().unwrap().trim();
        if line.is_empty() {
            continue;
        }
        let (ty, rest) = line
            .split_once(char::is_whitespace)
            .unwrap_or_else(|| panic!("bad line {raw:?}"));
        let rest = rest.trim();
        if let Some((name, value)) = rest.split_once('=') {
            out.constants.push(ParsedConstant {
                ty: ty.to_string(),
                name: name.trim().to_string(),
                value: value.trim().to_string(),
            });
        } else {
            let name = rest.split_whitespace().next().unwrap();
            assert!(
                rest.split_whitespace().count() == 1,
                "default values are not expected in these messages: {raw:?}"
            );
            out.fields.push(ParsedField {
                name: name.to_string(),
                ty: ty.to_string(),
            });
        }
    }
    out
}

fn split_srv(text: &str) -> (String, String) {
    let mut req = String::new();
    let mut resp = String::new();
    let mut in_resp = false;
    for line in text.lines() {
        if line.trim_end() == "---" {
            assert!(!in_resp, "two --- lines");
            in_resp = true;
            continue;
        }
        let target = if in_resp { &mut resp } else { &mut req };
        target.push_str(line);
        target.push('\n');
    }
    assert!(in_resp, "no --- line");
    (req, resp)
}

fn described(d: &MsgDescription) -> Parsed {
    Parsed {
        fields: d
            .fields
            .iter()
            .map(|f| ParsedField {
                name: f.name.into(),
                ty: f.ty.into(),
            })
            .collect(),
        constants: d
            .constants
            .iter()
            .map(|c| ParsedConstant {
                ty: c.ty.into(),
                name: c.name.into(),
                value: c.value.into(),
            })
            .collect(),
    }
}

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

// ------------------------------------------------------------------ fields and constants

#[test]
fn bfp_interfaces_msg_files_match_the_rust_structs() {
    let pkg = repo().join("msg/bfp_interfaces");
    for (file, d) in [
        ("msg/ForceEstimate.msg", ForceEstimate::DESCRIPTION),
        ("msg/Stiffness.msg", Stiffness::DESCRIPTION),
        ("msg/ContactEvent.msg", ContactEvent::DESCRIPTION),
    ] {
        let text = read(&pkg.join(file));
        assert_eq!(parse_msg(&text), described(&d), "{file} vs {}", d.type_name);
        assert_eq!(
            text, d.definition,
            "{file}: the Rust definition text is the file"
        );
    }
    let (req, resp) = split_srv(&read(&pkg.join("srv/RecomputeStiffness.srv")));
    assert_eq!(
        parse_msg(&req),
        described(&RecomputeStiffnessRequest::DESCRIPTION)
    );
    assert_eq!(
        parse_msg(&resp),
        described(&RecomputeStiffnessResponse::DESCRIPTION)
    );
    assert_eq!(req, RecomputeStiffnessRequest::DEFINITION);
    assert_eq!(resp, RecomputeStiffnessResponse::DEFINITION);

    // The CMakeLists names exactly the interface files that exist.
    let cmake = read(&pkg.join("CMakeLists.txt"));
    let mut listed: Vec<&str> = cmake
        .split('"')
        .filter(|s| s.ends_with(".msg") || s.ends_with(".srv"))
        .collect();
    listed.sort();
    let mut present = Vec::new();
    for dir in ["msg", "srv"] {
        for e in std::fs::read_dir(pkg.join(dir)).unwrap() {
            present.push(format!(
                "{dir}/{}",
                e.unwrap().file_name().to_string_lossy()
            ));
        }
    }
    present.sort();
    assert_eq!(listed, present, "CMakeLists.txt lists every .msg/.srv file");
}

#[test]
fn the_response_carries_the_stiffness_fields_flat() {
    let stiff: Vec<_> = Stiffness::DESCRIPTION.fields.iter().skip(1).collect(); // without header
    let resp: Vec<_> = RecomputeStiffnessResponse::DESCRIPTION
        .fields
        .iter()
        .collect();
    assert_eq!(
        resp[0],
        &Field {
            name: "success",
            ty: "bool"
        }
    );
    assert_eq!(
        resp[1],
        &Field {
            name: "message",
            ty: "string"
        }
    );
    assert_eq!(resp[2..].to_vec(), stiff);
}

#[test]
fn every_definition_text_parses_to_its_field_list() {
    for d in ALL_MESSAGES {
        assert_eq!(parse_msg(d.definition), described(d), "{}", d.type_name);
    }
}

#[test]
fn constants_match_the_rust_consts() {
    let fe: Vec<(&str, u8)> = vec![
        ("OK", ForceEstimate::OK),
        ("PAST_FORCE_MAXIMUM", ForceEstimate::PAST_FORCE_MAXIMUM),
        ("TIER_FALLBACK", ForceEstimate::TIER_FALLBACK),
        ("NO_PRESSURE_YET", ForceEstimate::NO_PRESSURE_YET),
        ("NO_SOLUTION", ForceEstimate::NO_SOLUTION),
        ("BAD_INPUT", ForceEstimate::BAD_INPUT),
    ];
    let ds: Vec<(&str, u8)> = vec![
        ("OK", DiagnosticStatus::OK),
        ("WARN", DiagnosticStatus::WARN),
        ("ERROR", DiagnosticStatus::ERROR),
        ("STALE", DiagnosticStatus::STALE),
    ];
    for (d, consts) in [
        (ForceEstimate::DESCRIPTION, fe),
        (DiagnosticStatus::DESCRIPTION, ds),
    ] {
        let parsed = parse_msg(d.definition).constants;
        assert_eq!(parsed.len(), consts.len(), "{}", d.type_name);
        for (p, (name, value)) in parsed.iter().zip(consts) {
            assert_eq!(p.name, name);
            assert_eq!(
                p.value.parse::<u8>().unwrap(),
                value,
                "{}.{name}",
                d.type_name
            );
        }
    }
}

/// The standard texts are the ROS 2 Kilted ones: compared with the installed
/// wheels when `scripts/setup-ros.sh` has made `.venv/`.
#[test]
fn standard_definitions_are_the_installed_kilted_files() {
    let share = repo().join(".venv/share");
    if !share.is_dir() {
        eprintln!("skipped: no .venv/share (run scripts/setup-ros.sh)");
        return;
    }
    for d in ALL_MESSAGES {
        if d.package() == "bfp_interfaces" {
            continue;
        }
        let p = share
            .join(d.package())
            .join("msg")
            .join(format!("{}.msg", d.name()));
        assert_eq!(read(&p), d.definition, "{}", d.type_name);
    }
    // And what setup-ros.sh installed for bfp_interfaces is the repo's text.
    let built = share.join("bfp_interfaces/msg/ForceEstimate.msg");
    if built.is_file() {
        assert_eq!(read(&built), ForceEstimate::DEFINITION);
    }
}

// ------------------------------------------------------------------ type names and schemas

#[test]
fn type_names() {
    assert_eq!(JointState::TYPE_NAME, "sensor_msgs/msg/JointState");
    assert_eq!(
        JointState::message_type_name().dds_msg_type(),
        "sensor_msgs::msg::dds_::JointState_"
    );
    assert_eq!(
        ForceEstimate::message_type_name().dds_msg_type(),
        "bfp_interfaces::msg::dds_::ForceEstimate_"
    );
    assert_eq!(
        DiagnosticArray::TYPE_NAME,
        "diagnostic_msgs/msg/DiagnosticArray"
    );
    let s = RecomputeStiffness::service_type_name();
    assert_eq!(
        (s.package_name(), s.type_name()),
        ("bfp_interfaces", "RecomputeStiffness")
    );
    for d in ALL_MESSAGES {
        assert_eq!(describe(d.type_name).unwrap().type_name, d.type_name);
        if d.type_name.contains("/msg/") {
            assert_eq!(describe(&d.short_name()).unwrap().type_name, d.type_name);
        }
    }
    assert!(describe("nope/msg/Nope").is_none());
}

fn msg_headers(schema: &str) -> Vec<String> {
    let lines: Vec<&str> = schema.lines().collect();
    let mut out = Vec::new();
    for (i, l) in lines.iter().enumerate() {
        if l.starts_with('=') {
            assert_eq!(*l, "=".repeat(80), "separator lines are exactly 80 '='");
            out.push(
                lines[i + 1]
                    .strip_prefix("MSG: ")
                    .expect("MSG: line after separator")
                    .to_string(),
            );
        }
    }
    out
}

#[test]
fn schema_text_has_each_dependency_once_in_rosbag2_order() {
    let s = ForceEstimate::schema_text();
    assert!(s.starts_with(FORCE_ESTIMATE_MSG));
    assert_eq!(
        msg_headers(&s),
        ["std_msgs/Header", "builtin_interfaces/Time"]
    );
    assert!(s.ends_with(TIME_MSG));
    let expected = format!(
        "{FORCE_ESTIMATE_MSG}\n{sep}\nMSG: std_msgs/Header\n{HEADER_MSG}\n{sep}\nMSG: builtin_interfaces/Time\n{TIME_MSG}",
        sep = SCHEMA_SEPARATOR
    );
    assert_eq!(s, expected);

    assert_eq!(
        msg_headers(&DiagnosticArray::schema_text()),
        [
            "diagnostic_msgs/DiagnosticStatus",
            "diagnostic_msgs/KeyValue",
            "std_msgs/Header",
            "builtin_interfaces/Time"
        ]
    );
    // Wrench's two Vector3 fields: Vector3 once.
    assert_eq!(
        msg_headers(&WrenchStamped::schema_text()),
        [
            "geometry_msgs/Wrench",
            "geometry_msgs/Vector3",
            "std_msgs/Header",
            "builtin_interfaces/Time"
        ]
    );
    assert_eq!(msg_headers(&Time::schema_text()), Vec::<String>::new());
    assert_eq!(
        schema_text("sensor_msgs/JointState").unwrap(),
        JointState::schema_text()
    );
    for d in ALL_MESSAGES {
        let s = schema_text(d.type_name).unwrap();
        let heads = msg_headers(&s);
        let mut uniq = heads.clone();
        uniq.sort();
        uniq.dedup();
        assert_eq!(
            uniq.len(),
            heads.len(),
            "{}: a dependency twice",
            d.type_name
        );
    }
}

// ------------------------------------------------------------------ CDR layout

/// Walks plain little-endian CDR (XCDR1, alignment relative to the body
/// start) of type `ty` driven by the parsed `.msg` texts, and returns the
/// value as JSON.
struct Walker<'a> {
    b: &'a [u8],
    pos: usize,
}

impl<'a> Walker<'a> {
    fn align(&mut self, n: usize) {
        while !self.pos.is_multiple_of(n) {
            assert_eq!(
                self.b[self.pos], 0,
                "padding byte at {} is not zero",
                self.pos
            );
            self.pos += 1;
        }
    }
    fn take(&mut self, n: usize) -> &'a [u8] {
        self.align(n.min(8));
        let s = &self.b[self.pos..self.pos + n];
        self.pos += n;
        s
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take(4).try_into().unwrap())
    }
    fn primitive(&mut self, ty: &str) -> Value {
        match ty {
            "bool" => {
                let v = self.take(1)[0];
                assert!(v <= 1, "bool byte {v}");
                Value::Bool(v == 1)
            }
            "byte" | "uint8" | "char" => json!(self.take(1)[0]),
            "int8" => json!(self.take(1)[0] as i8),
            "int16" => json!(i16::from_le_bytes(self.take(2).try_into().unwrap())),
            "uint16" => json!(u16::from_le_bytes(self.take(2).try_into().unwrap())),
            "int32" => json!(i32::from_le_bytes(self.take(4).try_into().unwrap())),
            "uint32" => json!(self.u32()),
            "int64" => json!(i64::from_le_bytes(self.take(8).try_into().unwrap())),
            "uint64" => json!(u64::from_le_bytes(self.take(8).try_into().unwrap())),
            "float32" => json!(f32::from_le_bytes(self.take(4).try_into().unwrap())),
            "float64" => json!(f64::from_le_bytes(self.take(8).try_into().unwrap())),
            "string" => {
                let n = self.u32() as usize;
                assert!(n >= 1, "a CDR string carries its NUL");
                let s = &self.b[self.pos..self.pos + n];
                self.pos += n;
                assert_eq!(s[n - 1], 0, "string NUL");
                Value::String(String::from_utf8(s[..n - 1].to_vec()).unwrap())
            }
            other => panic!("unexpected primitive {other}"),
        }
    }
    fn element(&mut self, ty: &str, package: &str) -> Value {
        if is_primitive(ty) {
            return self.primitive(ty);
        }
        let full = if ty.contains('/') {
            ty.to_string()
        } else {
            format!("{package}/{ty}")
        };
        let d = describe(&full).unwrap_or_else(|| panic!("unknown type {full}"));
        self.message(d)
    }
    fn message(&mut self, d: &MsgDescription) -> Value {
        let mut obj = serde_json::Map::new();
        // Driven by the parsed text, not by the Rust field list.
        for fl in parse_msg(d.definition).fields {
            let v = if let Some(elem) = fl.ty.strip_suffix("[]") {
                let n = self.u32();
                Value::Array((0..n).map(|_| self.element(elem, d.package())).collect())
            } else {
                assert!(
                    !fl.ty.contains('['),
                    "no fixed or bounded arrays expected: {}",
                    fl.ty
                );
                self.element(&fl.ty, d.package())
            };
            obj.insert(fl.name, v);
        }
        Value::Object(obj)
    }
}

fn check_layout<T: RosMessage + Serialize>(value: &T) {
    let body = to_cdr_body(value).unwrap();
    let mut w = Walker { b: &body, pos: 0 };
    let decoded = w.message(&T::DESCRIPTION);
    assert_eq!(
        w.pos,
        body.len(),
        "{}: the walk consumed every byte",
        T::TYPE_NAME
    );
    assert_eq!(
        decoded,
        serde_json::to_value(value).unwrap(),
        "{}: field values by name",
        T::TYPE_NAME
    );

    // Round trip through a full payload (header + body).
    let payload = to_cdr(value).unwrap();
    assert_eq!(payload[..4], CDR_LE_HEADER);
    assert_eq!(&payload[4..], &body[..]);
    let back: T = from_cdr(&payload).unwrap();
    assert_eq!(&back, value, "{}: CDR round trip", T::TYPE_NAME);
    // Trailing padding bytes (rclpy adds some) are ignored.
    let mut padded = payload.clone();
    padded.extend_from_slice(&[0, 0, 0]);
    assert_eq!(&from_cdr::<T>(&padded).unwrap(), value);
}

fn header(frame: &str) -> Header {
    Header {
        stamp: Time {
            sec: 1_700_000_123,
            nanosec: 456_789_012,
        },
        frame_id: frame.into(),
    }
}

#[test]
fn cdr_layout_and_round_trip_of_every_type() {
    check_layout(&Time {
        sec: -5,
        nanosec: 999_999_999,
    });
    check_layout(&header("pipette"));
    let state = |id: u8, label: &str| State {
        id,
        label: label.into(),
    };
    let transition = |id: u8, label: &str| Transition {
        id,
        label: label.into(),
    };
    check_layout(&TransitionEvent {
        timestamp: 5_000_000_000_123,
        transition: transition(
            Transition::TRANSITION_ON_CONFIGURE_SUCCESS,
            "transition_success",
        ),
        start_state: state(State::TRANSITION_STATE_CONFIGURING, "configuring"),
        goal_state: state(State::PRIMARY_STATE_INACTIVE, "inactive"),
    });
    check_layout(&TransitionDescription {
        transition: transition(Transition::TRANSITION_ACTIVATE, "activate"),
        start_state: state(State::PRIMARY_STATE_INACTIVE, "inactive"),
        goal_state: state(State::TRANSITION_STATE_ACTIVATING, "activating"),
    });
    check_layout(&Clock {
        clock: Time {
            sec: 5000,
            nanosec: 250_000_000,
        },
    });
    check_layout(&Header::default());
    check_layout(&JointState {
        header: header("piezo_frame"),
        name: vec!["piezo".into(), "z".into(), String::new()],
        position: vec![1.25e-6, -2.5e-7, 3.0],
        velocity: vec![4.0],
        effort: vec![],
    });
    check_layout(&JointState::default());
    check_layout(&FluidPressure {
        header: header("p"),
        fluid_pressure: 245.16625,
        variance: 0.5,
    });
    check_layout(&Vector3 {
        x: 1.0,
        y: 2.0,
        z: 3.0,
    });
    check_layout(&Wrench {
        force: Vector3 {
            x: 1.0,
            y: 2.0,
            z: 3.0,
        },
        torque: Vector3 {
            x: 4.0,
            y: 5.0,
            z: 6.0,
        },
    });
    check_layout(&WrenchStamped {
        header: header("bfp"),
        wrench: Wrench {
            force: Vector3 {
                x: 0.1,
                y: 0.2,
                z: -1.5e-11,
            },
            torque: Vector3 {
                x: 0.4,
                y: 0.5,
                z: 0.6,
            },
        },
    });
    check_layout(&KeyValue::new("rate_hz", 1000));
    let status = DiagnosticStatus {
        level: DiagnosticStatus::WARN,
        name: "bfp_force_node: estimation".into(),
        message: "no pressure yet".into(),
        hardware_id: "b".into(),
        values: vec![KeyValue::new("tier", "exact"), KeyValue::new("k", "x")],
    };
    check_layout(&status);
    check_layout(&DiagnosticArray {
        header: header("x"),
        status: vec![
            status.clone(),
            DiagnosticStatus {
                level: DiagnosticStatus::ERROR,
                ..Default::default()
            },
        ],
    });
    check_layout(&DiagnosticArray::default());
    let fe = ForceEstimate {
        header: header("cell"),
        deflection: 1.0e-7,
        force: 2.0e-12,
        contact_radius: 3.0e-7,
        stiffness: 4.0e-5,
        tension: 5.0e-5,
        curvature_radius: 6.0e-6,
        projection_length: 7.0e-6,
        pressure: 8.0,
        tier: "exact".into(),
        error_bound: 9.0e-4,
        force_error: 1.8e-15,
        force_uncertainty: 3.1e-14,
        valid: true,
        status: ForceEstimate::TIER_FALLBACK,
        message: "ok".into(),
    };
    check_layout(&fe);
    check_layout(&ForceEstimate {
        valid: false,
        tier: "table".into(),
        ..fe.clone()
    });
    check_layout(&ForceEstimate::default());
    check_layout(&Stiffness {
        header: header(""),
        pressure: 1.0,
        k_eq29: 2.0,
        k_eq29_uncertainty: 0.25,
        k_eq30: 3.0,
        k_evans: 4.0,
        tension: 5.0,
        cell_radius: 6.0,
        projection_length: 7.0,
        linear_range: 8.0,
        force_maximum: 9.0,
        force_minimum: -10.0,
    });
    let t = |sec, nanosec| Time { sec, nanosec };
    let ev = ContactEvent {
        header: header("piezo"),
        cycle: 7,
        contact_start: t(1_700_000_000, 1),
        contact_end: t(1_700_000_000, 250_000_001),
        contact_duration: 0.25,
        compressive_force: -2.0e-11,
        compressive_force_error: 1.0e-15,
        compressive_force_uncertainty: 2.5e-12,
        contact_radius: 7.5e-7,
        bond: true,
        rupture_stamp: t(1_700_000_001, 3),
        rupture_force: 3.0e-11,
        rupture_force_error: 2.0e-15,
        rupture_force_uncertainty: 4.5e-12,
        loading_rate: 3.0e-10,
        loading_rate_error: 4.0e-14,
        clamp_force: 1.0e-11,
        clamp_force_error: 5.0e-16,
        clamp_force_uncertainty: 1.5e-12,
        lifetime: 0.5,
        noise: 6.4e-13,
        baseline: 1.0e-14,
        samples: 1234,
        invalid_samples: 5,
    };
    check_layout(&ev);
    check_layout(&ContactEvent {
        bond: false,
        header: header(""),
        ..ev.clone()
    });
    check_layout(&ContactEvent::default());
    check_layout(&RecomputeStiffnessRequest { pressure: 245.0 });
    let tare = ParameterEvent {
        stamp: Time {
            sec: 1_700_000_000,
            nanosec: 5,
        },
        node: "/rig/bfp_force_node".into(),
        new_parameters: vec![],
        changed_parameters: vec![
            Parameter {
                name: "piezo_zero".into(),
                value: ParameterValue::from_scene(&bfp_force::scene::ParamValue::Double(1.25e-6)),
            },
            Parameter {
                name: "tier".into(),
                value: ParameterValue::from_scene(&bfp_force::scene::ParamValue::String(
                    "exact".into(),
                )),
            },
        ],
        deleted_parameters: vec![Parameter::default()],
    };
    check_layout(&tare);
    check_layout(&ParameterValue {
        r#type: 9,
        byte_array_value: vec![1, 2, 3],
        bool_array_value: vec![true, false],
        integer_array_value: vec![-1, 2],
        double_array_value: vec![0.5],
        string_array_value: vec!["a".into(), String::new()],
        ..Default::default()
    });
    assert_eq!(
        tare.changed_parameters[0].value.to_scene(),
        Some(bfp_force::scene::ParamValue::Double(1.25e-6))
    );
    check_layout(&RecomputeStiffnessResponse {
        success: true,
        message: "at 245 Pa".into(),
        pressure: 1.0,
        k_eq29: 2.0,
        k_eq29_uncertainty: 0.25,
        k_eq30: 3.0,
        k_evans: 4.0,
        tension: 5.0,
        cell_radius: 6.0,
        projection_length: 7.0,
        linear_range: 8.0,
        force_maximum: 9.0,
        force_minimum: -10.0,
    });
}

/// Byte offsets of a ForceEstimate, worked out by hand from the CDR rules:
/// a header with frame "ab" takes 4+4 (stamp) + 4+3 (string) = 15 bytes, so
/// `deflection` starts at 16 after one pad byte.
#[test]
fn force_estimate_offsets_by_hand() {
    let fe = ForceEstimate {
        header: Header {
            stamp: Time { sec: 1, nanosec: 2 },
            frame_id: "ab".into(),
        },
        deflection: 1.5,
        tier: "exact".into(),
        valid: true,
        status: ForceEstimate::BAD_INPUT,
        message: String::new(),
        force_uncertainty: f64::NAN,
        ..Default::default()
    };
    let b = to_cdr_body(&fe).unwrap();
    assert_eq!(&b[0..4], &1i32.to_le_bytes());
    assert_eq!(&b[4..8], &2u32.to_le_bytes());
    assert_eq!(&b[8..12], &3u32.to_le_bytes());
    assert_eq!(&b[12..15], b"ab\0");
    assert_eq!(b[15], 0);
    assert_eq!(&b[16..24], &1.5f64.to_le_bytes());
    // 7 more float64 up to pressure: 24 + 56 = 80; tier at 80: len 6 "exact\0" -> 90
    assert_eq!(&b[80..84], &6u32.to_le_bytes());
    assert_eq!(&b[84..90], b"exact\0");
    // error_bound aligned to 96, force_error at 104, force_uncertainty at
    // 112, valid at 120, status at 121, message len at 124
    assert_eq!(&b[90..96], &[0; 6]);
    assert_eq!(&b[112..120], &f64::NAN.to_le_bytes());
    assert_eq!(b[120], 1);
    assert_eq!(b[121], ForceEstimate::BAD_INPUT);
    assert_eq!(&b[124..128], &1u32.to_le_bytes());
    assert_eq!(b[128], 0);
    assert_eq!(b.len(), 129);
}

#[test]
fn time_conversions() {
    assert_eq!(
        Time::from_nanos(-1),
        Time {
            sec: -1,
            nanosec: 999_999_999
        }
    );
    assert_eq!(
        Time::from_nanos(1_500_000_000),
        Time {
            sec: 1,
            nanosec: 500_000_000
        }
    );
    assert_eq!(Time::from_nanos(-1).to_nanos(), -1);
    let t = Time {
        sec: 12,
        nanosec: 34,
    };
    let r: ros2_client::ROSTime = t.into();
    assert_eq!(Time::from(r), t);
    let b: ros2_client::builtin_interfaces::Time = t.into();
    assert_eq!(Time::from(b), t);
    // Same wire bytes as ros2-client's own Time.
    assert_eq!(to_cdr_body(&b).unwrap(), to_cdr_body(&t).unwrap());
    assert!(Time::now().sec > 1_600_000_000);
}

#[test]
fn bad_payloads_are_errors_not_panics() {
    assert!(from_cdr::<ForceEstimate>(&[]).is_err());
    assert!(from_cdr::<ForceEstimate>(&[0, 1, 0]).is_err());
    assert!(from_cdr::<ForceEstimate>(&[0, 1, 0, 0, 1, 2]).is_err());
    assert!(from_cdr::<ForceEstimate>(&[0, 9, 0, 0]).is_err());
    let mut p = to_cdr(&ForceEstimate::default()).unwrap();
    p.truncate(p.len() - 3);
    assert!(from_cdr::<ForceEstimate>(&p).is_err());
}

/// `tare` speaks `std_srvs/srv/Trigger`: the Kilted text, an empty request
/// that is one byte on the wire, a response of success and message.
#[test]
fn trigger_is_std_srvs_trigger() {
    let (req, resp) = split_srv(TRIGGER_SRV);
    assert_eq!(req, TriggerRequest::DEFINITION);
    assert_eq!(resp, TriggerResponse::DEFINITION);
    assert!(parse_msg(&req).fields.is_empty());
    assert_eq!(parse_msg(&resp), described(&TriggerResponse::DESCRIPTION));
    assert_eq!(
        to_cdr(&TriggerRequest::default()).unwrap(),
        vec![0x00, 0x01, 0x00, 0x00, 0x00]
    );
    let s = Trigger::service_type_name();
    assert_eq!((s.package_name(), s.type_name()), ("std_srvs", "Trigger"));
    let installed = repo().join(".venv/share/std_srvs/srv/Trigger.srv");
    if installed.is_file() {
        assert_eq!(read(&installed), TRIGGER_SRV);
    }
}

// ------------------------------------------------------------------ type hashes

/// The types the node records; each channel carries its hash.
const RECORDED: [&str; 8] = [
    JointState::TYPE_NAME,
    FluidPressure::TYPE_NAME,
    ForceEstimate::TYPE_NAME,
    WrenchStamped::TYPE_NAME,
    Stiffness::TYPE_NAME,
    DiagnosticArray::TYPE_NAME,
    ParameterEvent::TYPE_NAME,
    ContactEvent::TYPE_NAME,
];

/// The `type_hashes` of an installed interface's json: `(type, RIHS01 hash)`.
/// A service part (`pkg/srv/X_Request`) is in `share/pkg/srv/X.json`.
fn installed_hashes(share: &Path, type_name: &str) -> Option<Vec<(String, String)>> {
    let mut parts = type_name.split('/');
    let (pkg, kind, name) = (parts.next()?, parts.next()?, parts.next()?);
    let file = match kind {
        "srv" => name
            .trim_end_matches("_Request")
            .trim_end_matches("_Response"),
        _ => name,
    };
    let path = share.join(pkg).join(kind).join(format!("{file}.json"));
    let json: Value = serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()?;
    Some(
        json["type_hashes"]
            .as_array()?
            .iter()
            .map(|h| {
                (
                    h["type_name"].as_str().unwrap().to_string(),
                    h["hash_string"].as_str().unwrap().to_string(),
                )
            })
            .collect(),
    )
}

#[test]
fn type_hashes_are_the_installed_kilted_ones() {
    for t in RECORDED {
        let hash = type_hash(t).unwrap_or_else(|| panic!("{t}: recorded without a type hash"));
        assert!(
            hash.len() == 71
                && hash.starts_with("RIHS01_")
                && hash[7..]
                    .bytes()
                    .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b)),
            "{t}: {hash}"
        );
    }
    assert_eq!(type_hash("std_msgs/msg/String"), None);
    let share = repo().join(".venv/share");
    if !share.is_dir() {
        eprintln!(
            "skipped the comparison with the json files: no .venv/share (run scripts/setup-ros.sh)"
        );
        return;
    }
    let mut compared = 0;
    for d in ALL_MESSAGES {
        let Some(hashes) = installed_hashes(&share, d.type_name) else {
            assert!(
                d.package() != "bfp_interfaces",
                "{}: no json in .venv/share (run scripts/setup-ros.sh)",
                d.type_name
            );
            continue;
        };
        let installed = hashes
            .iter()
            .find(|(name, _)| name == d.type_name)
            .map(|(_, h)| h.as_str());
        let Some(ours) = type_hash(d.type_name) else {
            // A type added to ALL_MESSAGES that no channel records yet.
            eprintln!("{}: no entry in msgs::type_hash", d.type_name);
            continue;
        };
        if d.package() == "bfp_interfaces" {
            let kind = if d.type_name.contains("/srv/") {
                "srv"
            } else {
                "msg"
            };
            assert_eq!(
                installed,
                Some(ours),
                "{}: the hash of our own type is not the one the interface build \
                 produced (did its .{kind} text change? then rebuild with scripts/setup-ros.sh \
                 and put .venv/share/bfp_interfaces/{kind}/*.json's hash into msgs::type_hash)",
                d.type_name
            );
        } else {
            assert_eq!(installed, Some(ours), "{}", d.type_name);
        }
        compared += 1;
    }
    assert!(
        compared >= RECORDED.len(),
        "only {compared} hashes compared"
    );
}
