//! Who can reach an endpoint a router listens on: said when the router starts, so a plain
//! deployment opened beyond this machine does not go unnoticed.

/// How far an endpoint reaches, and how it is protected.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Exposure {
    /// Only this machine can reach it.
    Loopback,
    /// Other hosts can reach it in plain text: anyone who does can read the loop and command
    /// the arm.
    Open { protocol: String },
    /// Other hosts can reach it over TLS (mutual TLS if the configuration asks for it).
    Tls,
}

/// The exposure of an endpoint `proto/host:port[#options]`.
pub fn exposure(endpoint: &str) -> Exposure {
    let (protocol, rest) = endpoint.split_once('/').unwrap_or(("tcp", endpoint));
    let address = rest.split(['#', '?']).next().unwrap_or(rest);
    let host = match address.rsplit_once(':') {
        Some((h, _)) => h.trim_start_matches('[').trim_end_matches(']'),
        None => address,
    };
    let loopback = host == "localhost"
        || host
            .parse::<std::net::IpAddr>()
            .is_ok_and(|ip| ip.is_loopback());
    if loopback || matches!(protocol, "unixsock-stream" | "unixpipe") {
        Exposure::Loopback
    } else if matches!(protocol, "tls" | "quic") {
        Exposure::Tls
    } else {
        Exposure::Open {
            protocol: protocol.to_string(),
        }
    }
}

/// One line on who can reach `endpoints`.
pub fn notice(endpoints: &[String]) -> String {
    let open: Vec<&str> = endpoints
        .iter()
        .filter(|e| matches!(exposure(e), Exposure::Open { .. }))
        .map(String::as_str)
        .collect();
    if !open.is_empty() {
        format!(
            "{} in plain text, reachable beyond this machine: anyone who reaches it can read \
             the loop and command the arm (deploy/secure/ runs the loop over mutual TLS with \
             access control)",
            open.join(", ")
        )
    } else if endpoints.iter().all(|e| exposure(e) == Exposure::Loopback) {
        "loopback only: other hosts cannot reach this router (listen on another address, \
         e.g. -l tcp/0.0.0.0:7447, to open it)"
            .to_string()
    } else {
        "over TLS".to_string()
    }
}

/// The endpoints a Zenoh configuration listens on (a list, or lists per mode).
pub fn listen_endpoints(c: &zenoh::Config) -> Vec<String> {
    fn strings(v: &serde_json::Value, out: &mut Vec<String>) {
        match v {
            serde_json::Value::String(s) => out.push(s.clone()),
            serde_json::Value::Array(a) => a.iter().for_each(|x| strings(x, out)),
            serde_json::Value::Object(o) => o.values().for_each(|x| strings(x, out)),
            _ => {}
        }
    }
    let mut out = Vec::new();
    if let Some(v) = c
        .get_json("listen/endpoints")
        .ok()
        .and_then(|j| serde_json::from_str::<serde_json::Value>(&j).ok())
    {
        strings(&v, &mut out);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_are_told_apart_by_reach_and_protection() {
        assert_eq!(exposure("tcp/127.0.0.1:7447"), Exposure::Loopback);
        assert_eq!(exposure("tcp/[::1]:7447"), Exposure::Loopback);
        assert_eq!(exposure("tcp/localhost:7447"), Exposure::Loopback);
        assert_eq!(
            exposure("tcp/0.0.0.0:7447"),
            Exposure::Open {
                protocol: "tcp".into()
            }
        );
        assert_eq!(
            exposure("tcp/192.168.1.4:7447#iface=eth0"),
            Exposure::Open {
                protocol: "tcp".into()
            }
        );
        assert_eq!(exposure("tls/0.0.0.0:7447"), Exposure::Tls);
        assert!(notice(&["tcp/127.0.0.1:7447".into()]).starts_with("loopback only"));
        let open = notice(&["tcp/127.0.0.1:1".into(), "tcp/0.0.0.0:7447".into()]);
        assert!(
            open.starts_with("tcp/0.0.0.0:7447 in plain text") && open.contains("deploy/secure"),
            "{open}"
        );
    }

    #[test]
    fn the_listen_endpoints_of_a_configuration_are_read() {
        let mut c = zenoh::Config::default();
        c.insert_json5(
            "listen/endpoints",
            r#"["tcp/127.0.0.1:1", "tcp/0.0.0.0:2"]"#,
        )
        .unwrap();
        assert_eq!(listen_endpoints(&c), ["tcp/127.0.0.1:1", "tcp/0.0.0.0:2"]);
    }
}
