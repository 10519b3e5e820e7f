//! sros2 policies (feature `security`) turned into DDS permissions, as
//! sros2's `policy_to_permissions` transform does: each profile's topics,
//! services and actions, their names resolved in the profile's namespace
//! (`~` = the node's fully qualified name), become DDS topics (`rt/` for a
//! topic, `rq/...Request` and `rr/...Reply` for a service, the five
//! `_action/` topics and services of an action), ALLOW in an `allow_rule`,
//! DENY in a `deny_rule`; deny rules come first, since DDS takes the first
//! rule that matches. Every grant may also publish and read
//! `ros_discovery_info` (as sros2 adds), and denies everything else.

use super::keystore::{xsd_datetime, DOMAIN_MAX};

/// sros2's default policy: everything allowed (its enclave path is replaced
/// by the enclave's name).
pub const DEFAULT_POLICY: &str = r#"<policy version="0.2.0">
  <enclaves>
    <enclave path="*">
      <profiles>
        <profile ns="/" node="*">
          <topics publish="ALLOW" subscribe="ALLOW"><topic>*</topic></topics>
          <services reply="ALLOW" request="ALLOW"><service>*</service></services>
          <actions call="ALLOW" execute="ALLOW"><action>*</action></actions>
        </profile>
      </profiles>
    </enclave>
  </enclaves>
</policy>
"#;

/// The DDS topics one grant may (or may not) publish and subscribe.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Permissions {
    pub allow_publish: Vec<String>,
    pub allow_subscribe: Vec<String>,
    pub deny_publish: Vec<String>,
    pub deny_subscribe: Vec<String>,
}

fn push(v: &mut Vec<String>, s: String) {
    if !v.contains(&s) {
        v.push(s);
    }
}

/// A name resolved in a profile (`ns`, `node`) as rcl resolves it.
fn fully_qualified(name: &str, ns: &str, node: &str) -> String {
    let ns = ns.trim_end_matches('/');
    if name.starts_with('/') {
        name.to_string()
    } else if let Some(rest) = name.strip_prefix('~') {
        format!("{ns}/{node}{rest}")
    } else {
        format!("{ns}/{name}")
    }
}

impl Permissions {
    fn add(&mut self, allow: bool, publish: bool, topic: String) {
        let v = match (allow, publish) {
            (true, true) => &mut self.allow_publish,
            (true, false) => &mut self.allow_subscribe,
            (false, true) => &mut self.deny_publish,
            (false, false) => &mut self.deny_subscribe,
        };
        push(v, topic);
    }

    /// A service `fqn` as its client (`client`) or its server.
    fn service(&mut self, allow: bool, client: bool, fqn: &str) {
        let request = format!("rq{fqn}Request");
        let reply = format!("rr{fqn}Reply");
        self.add(allow, client, request);
        self.add(allow, !client, reply);
    }

    /// An action `fqn` as its client (`call`) or its server (`execute`).
    fn action(&mut self, allow: bool, call: bool, fqn: &str) {
        for s in ["send_goal", "cancel_goal", "get_result"] {
            self.service(allow, call, &format!("{fqn}/_action/{s}"));
        }
        for t in ["feedback", "status"] {
            self.add(allow, !call, format!("rt{fqn}/_action/{t}"));
        }
    }

    /// The signed-to-be permissions document of the enclave `name` (its
    /// certificate's subject `CN=name`), valid from now for `days`.
    pub fn to_xml(&self, name: &str, days: u32) -> String {
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs() as i64)
            .unwrap_or(0);
        let topics = |kind: &str, v: &[String]| -> String {
            if v.is_empty() {
                return String::new();
            }
            let mut s = format!("        <{kind}>\n          <topics>\n");
            for t in v {
                s += &format!("            <topic>{}</topic>\n", xml_escape(t));
            }
            s += &format!("          </topics>\n        </{kind}>\n");
            s
        };
        let rule = |tag: &str, publish: &[String], subscribe: &[String]| -> String {
            if publish.is_empty() && subscribe.is_empty() {
                return String::new();
            }
            format!(
                "      <{tag}>\n        <domains>\n          <id_range>\n            <min>0</min>\n            <max>{DOMAIN_MAX}</max>\n          </id_range>\n        </domains>\n{}{}      </{tag}>\n",
                topics("publish", publish),
                topics("subscribe", subscribe)
            )
        };
        let mut allow_publish = self.allow_publish.clone();
        let mut allow_subscribe = self.allow_subscribe.clone();
        push(&mut allow_publish, "ros_discovery_info".into());
        push(&mut allow_subscribe, "ros_discovery_info".into());
        let name = xml_escape(name);
        format!(
            r#"<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-Security/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="{name}">
      <subject_name>CN={name}</subject_name>
      <validity>
        <not_before>{}</not_before>
        <not_after>{}</not_after>
      </validity>
{}{}      <default>DENY</default>
    </grant>
  </permissions>
</dds>
"#,
            xsd_datetime(now),
            xsd_datetime(now + i64::from(days) * 86_400),
            rule("deny_rule", &self.deny_publish, &self.deny_subscribe),
            rule("allow_rule", &allow_publish, &allow_subscribe),
        )
    }
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The child elements `<tag>` of `n`.
fn elements<'a, 'i>(n: roxmltree::Node<'a, 'i>, tag: &str) -> Vec<roxmltree::Node<'a, 'i>> {
    n.children()
        .filter(|c| c.is_element() && c.tag_name().name() == tag)
        .collect()
}

/// The permissions of enclave `name` in an sros2 policy (`<policy>`,
/// `<enclaves>`, `<enclave path=...>`, `<profiles>`, `<profile ns= node=>`
/// with `<topics publish= subscribe=>`, `<services request= reply=>`,
/// `<actions call= execute=>`, each `ALLOW` or `DENY`). The enclave path
/// `*` (the default policy) matches any name.
pub fn permissions_from_policy(policy: &str, name: &str) -> Result<Permissions, String> {
    let doc = roxmltree::Document::parse(policy).map_err(|e| format!("not XML: {e}"))?;
    let root = doc.root_element();
    if root.tag_name().name() != "policy" {
        return Err(format!(
            "the root element is <{}>, an sros2 policy's is <policy>",
            root.tag_name().name()
        ));
    }
    let mut paths = Vec::new();
    let mut found = None;
    for enclaves in elements(root, "enclaves") {
        for e in elements(enclaves, "enclave") {
            let path = e.attribute("path").unwrap_or("");
            paths.push(path.to_string());
            if path == name || path == "*" {
                found = Some(e);
            }
        }
    }
    let enclave = found.ok_or_else(|| {
        format!(
            "no <enclave path=\"{name}\"> (the policy has: {})",
            paths.join(", ")
        )
    })?;
    let mut p = Permissions::default();
    let verdict = |n: roxmltree::Node<'_, '_>, attr: &str| -> Result<Option<bool>, String> {
        match n.attribute(attr) {
            None => Ok(None),
            Some("ALLOW") => Ok(Some(true)),
            Some("DENY") => Ok(Some(false)),
            Some(other) => Err(format!(
                "<{} {attr}=\"{other}\">: ALLOW or DENY",
                n.tag_name().name()
            )),
        }
    };
    for profiles in elements(enclave, "profiles") {
        for profile in elements(profiles, "profile") {
            let ns = profile.attribute("ns").unwrap_or("/");
            let node = profile.attribute("node").unwrap_or("*");
            // (group, member, the two attributes: (attribute, as client/publisher))
            type Kind = (&'static str, &'static str, [(&'static str, bool); 2]);
            const KINDS: [Kind; 3] = [
                ("topics", "topic", [("publish", true), ("subscribe", false)]),
                ("services", "service", [("request", true), ("reply", false)]),
                ("actions", "action", [("call", true), ("execute", false)]),
            ];
            for (group, member, attrs) in KINDS {
                for g in elements(profile, group) {
                    for (attr, first) in attrs {
                        let Some(allow) = verdict(g, attr)? else {
                            continue;
                        };
                        for m in elements(g, member) {
                            let text = m.text().unwrap_or("").trim();
                            if text.is_empty() {
                                return Err(format!("an empty <{member}> in <{group}>"));
                            }
                            let fqn = fully_qualified(text, ns, node);
                            match group {
                                "topics" => p.add(allow, first, format!("rt{fqn}")),
                                "services" => p.service(allow, first, &fqn),
                                _ => p.action(allow, first, &fqn),
                            }
                        }
                    }
                }
            }
        }
    }
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn policy_names_become_dds_topics() {
        let policy = r#"<policy version="0.2.0"><enclaves>
          <enclave path="/lab/viewer"><profiles><profile ns="/rig" node="viewer">
            <topics subscribe="ALLOW"><topic>force/estimate</topic></topics>
            <topics publish="DENY"><topic>/piezo/position</topic></topics>
            <services request="DENY"><service>~/x</service></services>
          </profile></profiles></enclave></enclaves></policy>"#;
        let p = permissions_from_policy(policy, "/lab/viewer").unwrap();
        assert_eq!(p.allow_subscribe, ["rt/rig/force/estimate"]);
        assert_eq!(
            p.deny_publish,
            ["rt/piezo/position", "rq/rig/viewer/xRequest"]
        );
        assert_eq!(p.deny_subscribe, ["rr/rig/viewer/xReply"]);
        assert!(permissions_from_policy(policy, "/other")
            .unwrap_err()
            .contains("/lab/viewer"));
    }

    #[test]
    fn the_default_policy_allows_everything() {
        let p = permissions_from_policy(DEFAULT_POLICY, "/any").unwrap();
        assert!(p.allow_publish.contains(&"rt/*".to_string()));
        assert!(p.allow_subscribe.contains(&"rq/*Request".to_string()));
        assert!(p.deny_publish.is_empty() && p.deny_subscribe.is_empty());
        let xml = p.to_xml("/any", 1);
        assert!(
            xml.contains("<subject_name>CN=/any</subject_name>"),
            "{xml}"
        );
        assert!(!xml.contains("deny_rule"), "{xml}");
    }
}
