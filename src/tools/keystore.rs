//! `bfp security` (feature `security`): SROS2 keystores and enclaves, laid
//! out as `ros2 security create_keystore` and `create_enclave` lay them out,
//! with sros2's defaults: one CA (EC P-256, SHA-256) serving as identity and
//! permissions CA, a signed governance that lets no unauthenticated
//! participant in and encrypts discovery, liveliness and every topic, and per
//! enclave a certificate `CN=/NAME`, its key, and permissions signed from an
//! sros2 policy (default: everything allowed). X.509 and S/MIME by OpenSSL.
//!
//! ```text
//! KEYSTORE/public/ca.cert.pem          (identity_ca.cert.pem, permissions_ca.cert.pem -> it)
//! KEYSTORE/private/ca.key.pem          (identity_ca.key.pem, permissions_ca.key.pem -> it)
//! KEYSTORE/enclaves/governance.xml, governance.p7s
//! KEYSTORE/enclaves/NAME/cert.pem, key.pem, permissions.xml, permissions.p7s,
//!                       identity_ca.cert.pem, permissions_ca.cert.pem, governance.p7s (links)
//! ```

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use openssl::asn1::{Asn1Integer, Asn1Time};
use openssl::bn::{BigNum, MsbOption};
use openssl::ec::{EcGroup, EcKey};
use openssl::hash::MessageDigest;
use openssl::nid::Nid;
use openssl::pkcs7::{Pkcs7, Pkcs7Flags};
use openssl::pkey::{PKey, Private};
use openssl::stack::Stack;
use openssl::x509::extension::BasicConstraints;
use openssl::x509::{X509Name, X509};

use crate::ros::security::enclave_dir;

/// Validity of every certificate and permission grant (sros2: 10 years).
pub const VALIDITY_DAYS: u32 = 3650;

/// The CA's common name (sros2's).
pub const CA_NAME: &str = "sros2CA";

/// ROS 2 domain ids the governance and the default permissions cover.
pub const DOMAIN_MAX: u16 = 232;

fn err(what: impl std::fmt::Display) -> impl Fn(openssl::error::ErrorStack) -> String {
    let what = what.to_string();
    move |e| format!("{what}: {e}")
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> String + '_ {
    move |e| format!("{}: {e}", path.display())
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), String> {
    std::fs::write(path, bytes).map_err(io(path))
}

/// A new EC P-256 key (sros2's curve).
fn p256_key() -> Result<PKey<Private>, String> {
    let group = EcGroup::from_curve_name(Nid::X9_62_PRIME256V1).map_err(err("P-256"))?;
    let key = EcKey::generate(&group).map_err(err("P-256 key"))?;
    PKey::from_ec_key(key).map_err(err("P-256 key"))
}

/// A certificate for `key` with subject `CN=common_name`, signed by
/// `issuer` (`None`: self-signed), valid from now for `days` (negative
/// `from_days` back-dates it, for tests of expired certificates).
pub fn certificate(
    common_name: &str,
    key: &PKey<Private>,
    issuer: Option<(&X509, &PKey<Private>)>,
    is_ca: bool,
    from_days: i64,
    days: u32,
) -> Result<X509, String> {
    let e = err(format!("certificate CN={common_name}"));
    let mut name = X509Name::builder().map_err(&e)?;
    name.append_entry_by_nid(Nid::COMMONNAME, common_name)
        .map_err(&e)?;
    let name = name.build();
    let mut b = X509::builder().map_err(&e)?;
    b.set_version(2).map_err(&e)?;
    let mut serial = BigNum::new().map_err(&e)?;
    serial.rand(127, MsbOption::MAYBE_ZERO, false).map_err(&e)?;
    let serial = Asn1Integer::from_bn(&serial).map_err(&e)?;
    b.set_serial_number(&serial).map_err(&e)?;
    b.set_subject_name(&name).map_err(&e)?;
    let now = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0);
    let start = now + from_days * 86_400;
    let not_before = Asn1Time::from_unix(start).map_err(&e)?;
    b.set_not_before(&not_before).map_err(&e)?;
    let not_after = Asn1Time::from_unix(start + i64::from(days) * 86_400).map_err(&e)?;
    b.set_not_after(&not_after).map_err(&e)?;
    b.set_pubkey(key).map_err(&e)?;
    let mut bc = BasicConstraints::new();
    bc.critical();
    if is_ca {
        bc.ca().pathlen(1);
    }
    b.append_extension(bc.build().map_err(&e)?).map_err(&e)?;
    match issuer {
        Some((ca, ca_key)) => {
            b.set_issuer_name(ca.subject_name()).map_err(&e)?;
            b.sign(ca_key, MessageDigest::sha256()).map_err(&e)?;
        }
        None => {
            b.set_issuer_name(&name).map_err(&e)?;
            b.sign(key, MessageDigest::sha256()).map_err(&e)?;
        }
    }
    Ok(b.build())
}

/// `document` signed by the CA as `openssl smime -sign -text` does
/// (S/MIME multipart/signed, detached SHA-256 signature): what sros2
/// writes and what RustDDS reads.
pub fn sign(document: &[u8], ca: &X509, ca_key: &PKey<Private>) -> Result<Vec<u8>, String> {
    let e = err("S/MIME signature");
    let flags = Pkcs7Flags::DETACHED | Pkcs7Flags::TEXT;
    let certs = Stack::new().map_err(&e)?;
    let p7 = Pkcs7::sign(ca, ca_key, &certs, document, flags).map_err(&e)?;
    p7.to_smime(document, flags).map_err(&e)
}

/// The governance document with sros2's defaults: unauthenticated
/// participants refused, join access control on, discovery and liveliness
/// encrypted, RTPS messages signed, and every topic's submessages
/// (`metadata_protection_kind`) and payloads (`data_protection_kind`)
/// encrypted. Payload protection needs the RustDDS fix in vendor/rustdds
/// (vendor/README.md): RustDDS 0.15.1 itself cannot decode a protected payload
/// whose DATA submessage was padded.
pub fn governance_xml() -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains>
        <id_range>
          <min>0</min>
          <max>{DOMAIN_MAX}</max>
        </id_range>
      </domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>SIGN</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
"#
    )
}

#[cfg(unix)]
fn link(target: &str, at: &Path) -> Result<(), String> {
    let _ = std::fs::remove_file(at);
    std::os::unix::fs::symlink(target, at).map_err(io(at))
}

/// What [`create_keystore`] and [`create_enclave`] made.
#[derive(Debug, Clone)]
pub struct Created {
    pub dir: PathBuf,
    pub files: Vec<String>,
}

/// `ros2 security create_keystore DIR`: the CA and the signed governance.
/// Refuses a folder that already holds a keystore.
pub fn create_keystore(dir: &Path) -> Result<Created, String> {
    if dir.join("public").join("ca.cert.pem").exists() {
        return Err(format!(
            "{}: already a keystore (public/ca.cert.pem exists)",
            dir.display()
        ));
    }
    for sub in ["public", "private", "enclaves"] {
        let d = dir.join(sub);
        std::fs::create_dir_all(&d).map_err(io(&d))?;
    }
    let key = p256_key()?;
    let ca = certificate(CA_NAME, &key, None, true, 0, VALIDITY_DAYS)?;
    let key_pem = key.private_key_to_pem_pkcs8().map_err(err("CA key"))?;
    let private = dir.join("private");
    write(&private.join("ca.key.pem"), &key_pem)?;
    #[cfg(unix)]
    std::fs::set_permissions(
        private.join("ca.key.pem"),
        std::os::unix::fs::PermissionsExt::from_mode(0o600),
    )
    .map_err(|e| format!("{}: {e}", private.join("ca.key.pem").display()))?;
    let public = dir.join("public");
    write(
        &public.join("ca.cert.pem"),
        &ca.to_pem().map_err(err("CA"))?,
    )?;
    for role in ["identity_ca", "permissions_ca"] {
        link("ca.cert.pem", &public.join(format!("{role}.cert.pem")))?;
        link("ca.key.pem", &private.join(format!("{role}.key.pem")))?;
    }
    let governance = governance_xml();
    let enclaves = dir.join("enclaves");
    write(&enclaves.join("governance.xml"), governance.as_bytes())?;
    write(
        &enclaves.join("governance.p7s"),
        &sign(governance.as_bytes(), &ca, &key)?,
    )?;
    Ok(Created {
        dir: dir.to_path_buf(),
        files: [
            "public/ca.cert.pem",
            "public/identity_ca.cert.pem",
            "public/permissions_ca.cert.pem",
            "private/ca.key.pem",
            "private/identity_ca.key.pem",
            "private/permissions_ca.key.pem",
            "enclaves/governance.xml",
            "enclaves/governance.p7s",
        ]
        .map(String::from)
        .to_vec(),
    })
}

fn read_ca(keystore: &Path, role: &str) -> Result<(X509, PKey<Private>), String> {
    let cert_path = keystore.join("public").join(format!("{role}.cert.pem"));
    let key_path = keystore.join("private").join(format!("{role}.key.pem"));
    let cert = std::fs::read(&cert_path).map_err(|e| {
        format!(
            "{}: {e} (is {} a keystore? bfp security create-keystore makes one)",
            cert_path.display(),
            keystore.display()
        )
    })?;
    let cert = X509::from_pem(&cert)
        .map_err(|_| format!("{}: not a PEM certificate", cert_path.display()))?;
    let key = std::fs::read(&key_path).map_err(io(&key_path))?;
    let key = PKey::private_key_from_pem(&key)
        .map_err(|_| format!("{}: not an unencrypted PEM key", key_path.display()))?;
    Ok((cert, key))
}

/// `ros2 security create_enclave KEYSTORE /NAME` (with `--policy`, the
/// permissions of the policy's enclave `/NAME`; without, everything allowed).
pub fn create_enclave(
    keystore: &Path,
    name: &str,
    policy: Option<&Path>,
) -> Result<Created, String> {
    if !name.starts_with('/') || name.len() < 2 || name.contains("//") {
        return Err(format!(
            "enclave {name:?}: an enclave name is /NAME or /NS/NAME"
        ));
    }
    let permissions = match policy {
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(io(p))?;
            super::policy::permissions_from_policy(&text, name)
                .map_err(|e| format!("{}: {e}", p.display()))?
        }
        None => super::policy::permissions_from_policy(super::policy::DEFAULT_POLICY, name)?,
    };
    let (identity_ca, identity_key) = read_ca(keystore, "identity_ca")?;
    let (permissions_ca, permissions_key) = read_ca(keystore, "permissions_ca")?;
    let governance = keystore.join("enclaves").join("governance.p7s");
    if !governance.is_file() {
        return Err(format!(
            "{}: missing (not a keystore?)",
            governance.display()
        ));
    }
    let dir = enclave_dir(keystore, name);
    std::fs::create_dir_all(&dir).map_err(io(&dir))?;
    let key = p256_key()?;
    let cert = certificate(
        name,
        &key,
        Some((&identity_ca, &identity_key)),
        false,
        0,
        VALIDITY_DAYS,
    )?;
    write(
        &dir.join("key.pem"),
        &key.private_key_to_pem_pkcs8().map_err(err("key"))?,
    )?;
    write(
        &dir.join("cert.pem"),
        &cert.to_pem().map_err(err("certificate"))?,
    )?;
    let grant = permissions.to_xml(name, VALIDITY_DAYS);
    write(&dir.join("permissions.xml"), grant.as_bytes())?;
    write(
        &dir.join("permissions.p7s"),
        &sign(grant.as_bytes(), &permissions_ca, &permissions_key)?,
    )?;
    // Links relative to the enclave's folder, as sros2 makes them.
    let depth = name.split('/').filter(|p| !p.is_empty()).count();
    let up = "../".repeat(depth);
    link(
        &format!("{up}../public/identity_ca.cert.pem"),
        &dir.join("identity_ca.cert.pem"),
    )?;
    link(
        &format!("{up}../public/permissions_ca.cert.pem"),
        &dir.join("permissions_ca.cert.pem"),
    )?;
    link(&format!("{up}governance.p7s"), &dir.join("governance.p7s"))?;
    Ok(Created {
        dir,
        files: [
            "cert.pem",
            "key.pem",
            "identity_ca.cert.pem",
            "permissions_ca.cert.pem",
            "governance.p7s",
            "permissions.xml",
            "permissions.p7s",
        ]
        .map(String::from)
        .to_vec(),
    })
}

/// UTC `YYYY-MM-DDTHH:MM:SS` of a Unix time (the permissions' validity).
pub fn xsd_datetime(unix: i64) -> String {
    let days = unix.div_euclid(86_400);
    let secs = unix.rem_euclid(86_400);
    // Civil from days (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    let mut s = String::new();
    let _ = write!(
        s,
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}",
        secs / 3600,
        secs / 60 % 60,
        secs % 60
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn datetimes_are_utc_calendar_dates() {
        assert_eq!(xsd_datetime(0), "1970-01-01T00:00:00");
        assert_eq!(xsd_datetime(951_782_400), "2000-02-29T00:00:00");
        assert_eq!(xsd_datetime(4_102_444_799), "2099-12-31T23:59:59");
    }
}
