//! DDS-Security as rcl switches it on: the `ROS_SECURITY_*` variables, the
//! enclave of a process in an sros2 keystore, its files checked before any
//! DDS is opened, and the participant built with RustDDS's built-in plugins
//! (authentication PKI-DH, access control by signed permissions, AES-GCM).
//!
//! - `ROS_SECURITY_ENABLE`: `true` switches security on (anything else: off);
//! - `ROS_SECURITY_KEYSTORE`: the keystore (`enclaves/`, `public/`, `private/`);
//! - `ROS_SECURITY_ENCLAVE_OVERRIDE`: the enclave, before `--enclave` and
//!   the process's default (the node's fully qualified name);
//! - `ROS_SECURITY_STRATEGY`: `Enforce` refuses to start without valid
//!   files; anything else is `Permissive`: missing files start unsecured,
//!   with a warning (files that are there and invalid are refused in both).
//!
//! A build without the cargo feature `security` refuses `ROS_SECURITY_ENABLE=true`.

use std::net::Ipv4Addr;
use std::path::{Path, PathBuf};

use rustdds::DomainParticipantBuilder;

use super::args::{DiscoveryRange, RosEnv};

/// The files rcl (rmw_dds_common) requires in an enclave, in the order checked.
pub const ENCLAVE_FILES: [&str; 6] = [
    "identity_ca.cert.pem",
    "cert.pem",
    "key.pem",
    "permissions_ca.cert.pem",
    "governance.p7s",
    "permissions.p7s",
];

/// What `ROS_SECURITY_STRATEGY` asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Strategy {
    Enforce,
    #[default]
    Permissive,
}

/// The `ROS_SECURITY_*` variables as read.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct SecurityEnv {
    pub enable: bool,
    pub keystore: Option<PathBuf>,
    pub enclave_override: Option<String>,
    pub strategy: Strategy,
}

impl SecurityEnv {
    /// Reads the variables through `get`; values rcl would ignore become
    /// warnings in `warnings`.
    pub fn read(get: &impl Fn(&str) -> Option<String>, warnings: &mut Vec<String>) -> SecurityEnv {
        let var = |k: &str| {
            get(k)
                .map(|s| s.trim().to_string())
                .filter(|s| !s.is_empty())
        };
        let enable = match var("ROS_SECURITY_ENABLE").as_deref() {
            Some("true") => true,
            None | Some("false") => false,
            Some(other) => {
                warnings.push(format!(
                    "ROS_SECURITY_ENABLE={other:?} is neither true nor false: security stays off"
                ));
                false
            }
        };
        let strategy = match var("ROS_SECURITY_STRATEGY").as_deref() {
            Some("Enforce") => Strategy::Enforce,
            None | Some("Permissive") => Strategy::Permissive,
            Some(other) => {
                if enable {
                    warnings.push(format!(
                        "ROS_SECURITY_STRATEGY={other:?} is neither Enforce nor Permissive: Permissive"
                    ));
                }
                Strategy::Permissive
            }
        };
        SecurityEnv {
            enable,
            keystore: var("ROS_SECURITY_KEYSTORE").map(PathBuf::from),
            enclave_override: var("ROS_SECURITY_ENCLAVE_OVERRIDE"),
            strategy,
        }
    }
}

/// How a process's participant is secured.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum Security {
    /// No DDS-Security (not asked for, or Permissive without files).
    #[default]
    Off,
    /// Secured with the enclave `name` of a keystore, its files in `dir`.
    Enclave { name: String, dir: PathBuf },
}

/// The outcome of [`resolve`]: how to secure, and what to warn about.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Resolved {
    pub security: Security,
    pub warnings: Vec<String>,
}

/// True when this build has DDS-Security (the cargo feature `security`).
pub const BUILT_WITH_SECURITY: bool = cfg!(feature = "security");

/// The enclave's folder in a keystore: `KEYSTORE/enclaves/NAME`.
pub fn enclave_dir(keystore: &Path, enclave: &str) -> PathBuf {
    let mut dir = keystore.join("enclaves");
    for part in enclave.split('/').filter(|p| !p.is_empty()) {
        dir.push(part);
    }
    dir
}

/// Decides how `program` secures its participant: the enclave is
/// `ROS_SECURITY_ENCLAVE_OVERRIDE`, else `enclave_arg` (`--enclave`), else
/// `default_enclave`. An error is one line naming what is missing or wrong.
pub fn resolve(
    env: &SecurityEnv,
    enclave_arg: Option<&str>,
    default_enclave: &str,
) -> Result<Resolved, String> {
    let warnings = Vec::new();
    if !env.enable {
        return Ok(Resolved {
            security: Security::Off,
            warnings,
        });
    }
    if !BUILT_WITH_SECURITY {
        return Err(
            "ROS_SECURITY_ENABLE=true, but this build has no DDS-Security \
             (rebuild with `cargo build --release --features security`)"
                .into(),
        );
    }
    let enclave = env
        .enclave_override
        .as_deref()
        .or(enclave_arg)
        .unwrap_or(default_enclave)
        .to_string();
    if !enclave.starts_with('/') {
        return Err(format!(
            "enclave {enclave:?}: an enclave name is absolute (starts with /)"
        ));
    }
    let enforce = env.strategy == Strategy::Enforce;
    let missing = |what: String, warnings: Vec<String>| -> Result<Resolved, String> {
        if enforce {
            Err(format!("ROS_SECURITY_STRATEGY=Enforce: {what}"))
        } else {
            let mut warnings = warnings;
            warnings.push(format!(
                "ROS_SECURITY_STRATEGY=Permissive: {what}; starting WITHOUT DDS-Security"
            ));
            Ok(Resolved {
                security: Security::Off,
                warnings,
            })
        }
    };
    let Some(keystore) = env.keystore.as_deref() else {
        return missing("ROS_SECURITY_KEYSTORE is not set".into(), warnings);
    };
    let dir = enclave_dir(keystore, &enclave);
    if !dir.is_dir() {
        return missing(
            format!("enclave {enclave}: no folder {}", dir.display()),
            warnings,
        );
    }
    for f in ENCLAVE_FILES {
        let p = dir.join(f);
        if !p.is_file() {
            return missing(
                format!("enclave {enclave}: missing {}", p.display()),
                warnings,
            );
        }
    }
    check::enclave(&dir).map_err(|e| format!("enclave {enclave}: {e}"))?;
    Ok(Resolved {
        security: Security::Enclave { name: enclave, dir },
        warnings,
    })
}

/// A participant builder for `env`'s domain and discovery range, secured as
/// `security` says.
pub fn participant_builder(env: &RosEnv, security: &Security) -> DomainParticipantBuilder {
    let mut builder = DomainParticipantBuilder::new(env.domain_id);
    if env.discovery == DiscoveryRange::Localhost {
        builder = builder.with_only_networks([Ipv4Addr::LOCALHOST]);
    }
    match security {
        Security::Off => builder,
        #[cfg(feature = "security")]
        Security::Enclave { dir, .. } => builder.builtin_security(
            rustdds::DomainParticipantSecurityConfigFiles::with_ros_default_names(
                dir,
                String::new(),
            ),
        ),
        // Not constructible without the feature: resolve() refuses first.
        #[cfg(not(feature = "security"))]
        Security::Enclave { .. } => builder,
    }
}

/// The one way a client process (`bfp load`, `bfp param`, `bfp play`)
/// opens its ROS 2 context: security resolved as [`resolve`] does (the
/// enclave `ROS_SECURITY_ENCLAVE_OVERRIDE`, else `enclave`, its
/// `--enclave`, else `default_enclave`, its fully qualified node name), each
/// warning printed on stderr as `PROGRAM: warning: ...`, then the
/// participant built for `env`'s domain and discovery range
/// ([`participant_builder`]; ros2-client's `Context::new` would ignore
/// `ROS_DOMAIN_ID`). Also returns how it is secured. An error is one line.
pub fn client_context(
    env: &RosEnv,
    enclave: Option<&str>,
    default_enclave: &str,
    program: &str,
) -> Result<(ros2_client::Context, Security), String> {
    let resolved = resolve(&env.security, enclave, default_enclave)?;
    for w in &resolved.warnings {
        eprintln!("{program}: warning: {w}");
    }
    let participant = participant_builder(env, &resolved.security)
        .build()
        .map_err(|e| format!("DDS participant: {e:?}"))?;
    let context = ros2_client::Context::from_domain_participant(participant)
        .map_err(|e| format!("DDS context: {e:?}"))?;
    Ok((context, resolved.security))
}

/// A short description for the node's start-up line.
pub fn describe(security: &Security) -> String {
    match security {
        Security::Off => "DDS-Security off".into(),
        Security::Enclave { name, dir } => {
            format!("DDS-Security on, enclave {name} ({})", dir.display())
        }
    }
}

#[cfg(not(feature = "security"))]
mod check {
    pub fn enclave(_dir: &std::path::Path) -> Result<(), String> {
        Ok(())
    }
}

/// The enclave's files checked as RustDDS will use them, so that a refusal
/// names the file (RustDDS's own errors name none, and it checks no
/// certificate's validity period).
#[cfg(feature = "security")]
mod check {
    use std::path::Path;

    use openssl::asn1::Asn1Time;
    use openssl::pkcs7::{Pkcs7, Pkcs7Flags};
    use openssl::pkey::{PKey, Private};
    use openssl::stack::Stack;
    use openssl::x509::store::X509StoreBuilder;
    use openssl::x509::X509;

    fn read(dir: &Path, name: &str) -> Result<Vec<u8>, String> {
        let p = dir.join(name);
        std::fs::read(&p).map_err(|e| format!("{}: {e}", p.display()))
    }

    fn cert(dir: &Path, name: &str) -> Result<X509, String> {
        let c = X509::from_pem(&read(dir, name)?)
            .map_err(|_| format!("{}: not a PEM X.509 certificate", dir.join(name).display()))?;
        let now = Asn1Time::days_from_now(0).map_err(|e| e.to_string())?;
        if c.not_after() < now {
            return Err(format!(
                "{}: expired on {}",
                dir.join(name).display(),
                c.not_after()
            ));
        }
        if c.not_before() > now {
            return Err(format!(
                "{}: not valid before {}",
                dir.join(name).display(),
                c.not_before()
            ));
        }
        Ok(c)
    }

    fn key(dir: &Path) -> Result<PKey<Private>, String> {
        PKey::private_key_from_pem(&read(dir, "key.pem")?).map_err(|_| {
            format!(
                "{}: not an unencrypted PEM private key",
                dir.join("key.pem").display()
            )
        })
    }

    /// A signed document (S/MIME, as `openssl smime -sign` writes it)
    /// verified against the permissions CA.
    fn signed(dir: &Path, name: &str, ca: &X509) -> Result<(), String> {
        let p = dir.join(name);
        let bad = |why: &str| format!("{}: {why}", p.display());
        let (pkcs7, content) = Pkcs7::from_smime(&read(dir, name)?)
            .map_err(|_| bad("not an S/MIME signed document"))?;
        let mut store = X509StoreBuilder::new().map_err(|e| e.to_string())?;
        store.add_cert(ca.clone()).map_err(|e| e.to_string())?;
        let store = store.build();
        let mut certs = Stack::new().map_err(|e| e.to_string())?;
        certs.push(ca.clone()).map_err(|e| e.to_string())?;
        let mut out = Vec::new();
        pkcs7
            .verify(
                &certs,
                &store,
                content.as_deref(),
                Some(&mut out),
                Pkcs7Flags::TEXT,
            )
            .map_err(|_| bad("its signature does not verify against permissions_ca.cert.pem"))
    }

    pub fn enclave(dir: &Path) -> Result<(), String> {
        let identity_ca = cert(dir, "identity_ca.cert.pem")?;
        let own = cert(dir, "cert.pem")?;
        let ca_key = identity_ca.public_key().map_err(|e| e.to_string())?;
        if !own.verify(&ca_key).unwrap_or(false) {
            return Err(format!(
                "{}: its signature does not verify against identity_ca.cert.pem",
                dir.join("cert.pem").display()
            ));
        }
        let key = key(dir)?;
        let public = own.public_key().map_err(|e| e.to_string())?;
        if !public.public_eq(&key) {
            return Err(format!(
                "{}: not the key of cert.pem",
                dir.join("key.pem").display()
            ));
        }
        let permissions_ca = cert(dir, "permissions_ca.cert.pem")?;
        signed(dir, "governance.p7s", &permissions_ca)?;
        signed(dir, "permissions.p7s", &permissions_ca)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(pairs: &[(&str, &str)]) -> (SecurityEnv, Vec<String>) {
        let mut w = Vec::new();
        let get = |k: &str| {
            pairs
                .iter()
                .find(|(n, _)| *n == k)
                .map(|(_, v)| v.to_string())
        };
        (SecurityEnv::read(&get, &mut w), w)
    }

    #[test]
    fn the_variables_read_as_rcl_reads_them() {
        let (e, w) = env(&[]);
        assert_eq!(e, SecurityEnv::default());
        assert!(w.is_empty());
        let (e, _) = env(&[
            ("ROS_SECURITY_ENABLE", "true"),
            ("ROS_SECURITY_STRATEGY", "Enforce"),
            ("ROS_SECURITY_KEYSTORE", "/ks"),
            ("ROS_SECURITY_ENCLAVE_OVERRIDE", "/lab/viewer"),
        ]);
        assert!(e.enable);
        assert_eq!(e.strategy, Strategy::Enforce);
        assert_eq!(e.keystore.as_deref(), Some(Path::new("/ks")));
        assert_eq!(e.enclave_override.as_deref(), Some("/lab/viewer"));
        let (e, w) = env(&[("ROS_SECURITY_ENABLE", "yes")]);
        assert!(!e.enable);
        assert!(w[0].contains("ROS_SECURITY_ENABLE"), "{w:?}");
    }

    #[test]
    fn security_off_needs_nothing() {
        let r = resolve(&SecurityEnv::default(), Some("/x"), "/bfp_force_node").unwrap();
        assert_eq!(r.security, Security::Off);
    }

    #[test]
    fn enclave_folders_follow_the_name() {
        assert_eq!(
            enclave_dir(Path::new("/ks"), "/lab/driver"),
            PathBuf::from("/ks/enclaves/lab/driver")
        );
    }

    #[cfg(not(feature = "security"))]
    #[test]
    fn a_build_without_the_feature_refuses_security() {
        let (e, _) = env(&[("ROS_SECURITY_ENABLE", "true")]);
        let err = resolve(&e, None, "/bfp_force_node").unwrap_err();
        assert!(err.contains("--features security"), "{err}");
    }

    #[cfg(feature = "security")]
    #[test]
    fn missing_files_refuse_under_enforce_and_warn_under_permissive() {
        let dir = std::env::temp_dir().join(format!("bfp-sec-unit-{}", std::process::id()));
        let (mut e, _) = env(&[("ROS_SECURITY_ENABLE", "true")]);
        e.keystore = Some(dir.clone());
        e.strategy = Strategy::Enforce;
        let err = resolve(&e, Some("/lab/node"), "/bfp_force_node").unwrap_err();
        assert!(err.contains("lab/node"), "{err}");
        e.strategy = Strategy::Permissive;
        let r = resolve(&e, Some("/lab/node"), "/bfp_force_node").unwrap();
        assert_eq!(r.security, Security::Off);
        assert!(r.warnings[0].contains("WITHOUT"), "{:?}", r.warnings);
        e.keystore = None;
        e.strategy = Strategy::Enforce;
        let err = resolve(&e, None, "/bfp_force_node").unwrap_err();
        assert!(err.contains("ROS_SECURITY_KEYSTORE"), "{err}");
    }
}
