//! The Zenoh configurations of a deployment over mutual TLS: a router that accepts only
//! clients holding a certificate of the deployment's authority, and a client per identity of
//! [`crate::certs`]. The certificates' paths are written as given (relative ones are taken
//! from the working directory of the process that reads the configuration).

use std::path::Path;

use serde_json::{json, Value};

use gannet_schema::keys::TOPICS;
use gannet_schema::SERVICES;

/// The files of one identity, or of the authority (`ca`), in `dir`: its certificate and its
/// key.
pub fn files(dir: &Path, identity: &str) -> (std::path::PathBuf, std::path::PathBuf) {
    (
        dir.join(format!("{identity}.pem")),
        dir.join(format!("{identity}.key")),
    )
}

/// The TLS settings of `identity`, whose files are in `certs`: it proves who it is with its
/// certificate, and trusts only the authority's.
fn tls(certs: &Path, identity: &str, listen: bool) -> Value {
    let (ca, _) = files(certs, "ca");
    let (cert, key) = files(certs, identity);
    let s = |p: &Path| p.display().to_string();
    let mut t = json!({
        "root_ca_certificate": s(&ca),
        "enable_mtls": true,
        "connect_certificate": s(&cert),
        "connect_private_key": s(&key),
        "verify_name_on_connect": true,
    });
    if listen {
        t["listen_certificate"] = json!(s(&cert));
        t["listen_private_key"] = json!(s(&key));
    }
    t
}

/// The router of a secure deployment: listens on `listen` (tls/… endpoints), mutual TLS,
/// and the access policy of [`access_control`].
pub fn router(certs: &Path, listen: &[String]) -> Value {
    json!({
        "mode": "router",
        "listen": { "endpoints": listen },
        "scouting": { "multicast": { "enabled": false } },
        "transport": { "link": { "tls": tls(certs, "router", true) } },
        "access_control": access_control(),
    })
}

/// Every kind of message the access control tells apart.
const ALL: [&str; 9] = [
    "put",
    "delete",
    "declare_subscriber",
    "query",
    "reply",
    "declare_queryable",
    "liveliness_token",
    "liveliness_query",
    "declare_liveliness_subscriber",
];
/// What a reader sends: interest, not data.
const READ: [&str; 4] = [
    "declare_subscriber",
    "query",
    "declare_liveliness_subscriber",
    "liveliness_query",
];

/// A topic's key for any robot, and the keys its advanced publisher and subscribers use
/// beside it (the cache, heartbeats and their liveliness tokens, under `@adv`, which
/// wildcards do not match).
fn topic_keys(publisher: &str, name: &str) -> [String; 2] {
    let k = format!("gannet/*/{publisher}/{name}");
    let adv = format!("{k}/@adv/**");
    [k, adv]
}

/// The router's access policy, from the table of topics ([`TOPICS`]): by default nothing
/// passes. A service (by its certificate's common name) may put, answer queries and declare
/// liveliness on its own topics and its own liveliness token only, and subscribe to and query
/// the topics it reads (and its own), and the services' liveliness; the monitor may
/// subscribe to and query everything, and put nothing. Everything a subject may ask for is
/// delivered to it.
pub fn access_control() -> Value {
    let mut rules = vec![json!({
        "id": "deliver",
        "permission": "allow",
        "flows": ["egress"],
        "messages": ALL,
        "key_exprs": ["gannet/**", "gannet/*/*/*/@adv/**"],
    })];
    let mut policies = vec![];
    let subjects: Vec<&str> = SERVICES.iter().copied().chain(["monitor"]).collect();
    for &s in &subjects {
        let own: Vec<String> = TOPICS
            .iter()
            .filter(|t| t.publisher == s)
            .flat_map(|t| topic_keys(t.publisher, t.name))
            .chain((s != "monitor").then(|| format!("gannet/*/alive/{s}")))
            .collect();
        let read: Vec<[String; 2]> = if s == "monitor" {
            vec![["gannet/**".to_string(), "gannet/*/*/*/@adv/**".to_string()]]
        } else {
            TOPICS
                .iter()
                .filter(|t| t.publisher == s || t.readers.contains(&s))
                .map(|t| topic_keys(t.publisher, t.name))
                .chain([[
                    "gannet/*/alive/*".to_string(),
                    "gannet/*/alive/*".to_string(),
                ]])
                .collect()
        };
        let mut ids = vec![];
        if !own.is_empty() {
            rules.push(json!({
                "id": format!("{s}-publishes"),
                "permission": "allow",
                "flows": ["ingress"],
                "messages": ALL,
                "key_exprs": own,
            }));
            ids.push(format!("{s}-publishes"));
        }
        let mut plain: Vec<&String> = read.iter().map(|[k, _]| k).collect();
        plain.dedup();
        rules.push(json!({
            "id": format!("{s}-reads"),
            "permission": "allow",
            "flows": ["ingress"],
            "messages": READ,
            "key_exprs": plain,
        }));
        // A reader's advanced subscriber declares its own liveliness token under @adv.
        let adv: Vec<&String> = read
            .iter()
            .map(|[_, a]| a)
            .filter(|a| a.contains("@adv"))
            .collect();
        rules.push(json!({
            "id": format!("{s}-reads-history"),
            "permission": "allow",
            "flows": ["ingress"],
            "messages": READ.iter().copied().chain(["liveliness_token"]).collect::<Vec<_>>(),
            "key_exprs": adv,
        }));
        ids.extend([format!("{s}-reads"), format!("{s}-reads-history")]);
        policies.push(json!({ "rules": ids, "subjects": [s] }));
    }
    policies.push(json!({ "rules": ["deliver"], "subjects": subjects }));
    json!({
        "enabled": true,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects
            .iter()
            .map(|s| json!({ "id": s, "cert_common_names": [s] }))
            .collect::<Vec<_>>(),
        "policies": policies,
    })
}

/// A client of a secure deployment's router at `connect`, as `identity`.
pub fn client(certs: &Path, identity: &str, connect: &[String]) -> Value {
    json!({
        "mode": "client",
        // Wait for the router (30 s) rather than fail at once: processes start in any order.
        "connect": { "endpoints": connect, "timeout_ms": { "router": -1, "peer": -1, "client": 30000 } },
        "scouting": { "multicast": { "enabled": false } },
        "transport": { "link": { "tls": tls(certs, identity, false) } },
    })
}

/// A configuration as Zenoh takes it.
pub fn to_config(v: &Value) -> anyhow::Result<zenoh::Config> {
    zenoh::Config::from_json5(&v.to_string()).map_err(|e| anyhow::anyhow!("{e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The key expressions of `rule` in the policy.
    fn keys_of(acl: &Value, rule: &str) -> Vec<String> {
        acl["rules"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["id"] == rule)
            .map(|r| {
                r["key_exprs"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|k| k.as_str().unwrap().to_string())
                    .collect()
            })
            .unwrap_or_default()
    }

    #[test]
    fn the_policy_follows_the_table_of_topics() {
        let acl = access_control();
        assert_eq!(acl["default_permission"], "deny");
        for t in TOPICS {
            let [key, adv] = topic_keys(t.publisher, t.name);
            for s in SERVICES {
                let publishes = keys_of(&acl, &format!("{s}-publishes"));
                assert_eq!(
                    publishes.contains(&key) && publishes.contains(&adv),
                    s == t.publisher,
                    "{s} publishing {key}"
                );
                let reads = keys_of(&acl, &format!("{s}-reads"));
                let history = keys_of(&acl, &format!("{s}-reads-history"));
                let want = s == t.publisher || t.readers.contains(&s);
                assert_eq!(reads.contains(&key), want, "{s} reading {key}");
                assert_eq!(history.contains(&adv), want, "{s} reading {adv}");
            }
        }
        // The monitor reads everything and publishes nothing.
        assert!(keys_of(&acl, "monitor-publishes").is_empty());
        assert_eq!(keys_of(&acl, "monitor-reads"), ["gannet/**"]);
        // Each service, and only it, declares its own liveliness token.
        for s in SERVICES {
            let own = format!("gannet/*/alive/{s}");
            for o in SERVICES {
                assert_eq!(
                    keys_of(&acl, &format!("{o}-publishes")).contains(&own),
                    o == s
                );
            }
        }
    }
}
