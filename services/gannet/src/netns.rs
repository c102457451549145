//! Two "hosts" on one machine: two network namespaces joined by a veth pair, each with its
//! own address, as two machines on a link would have. The two-host test and
//! `gannet bench loop` run the router, plant, vision, controller and experiment in host A and
//! the learner in host B, so that they talk only by TCP across the link. Needs root and `ip`
//! (iproute2); [`TwoHosts::unavailable`] says why not, where not.

use std::process::Command;

use anyhow::{bail, Context, Result};

/// The two namespaces and their link; both are deleted when this is dropped.
#[derive(Debug)]
pub struct TwoHosts {
    /// Namespace of host A (router and four services).
    pub a: String,
    /// Namespace of host B (the learner).
    pub b: String,
    /// The link's end in each namespace.
    pub link_a: String,
    pub link_b: String,
    pub addr_a: String,
    pub addr_b: String,
}

fn ip(args: &[&str]) -> Result<()> {
    let o = Command::new("ip")
        .args(args)
        .output()
        .context("running `ip` (iproute2)")?;
    if !o.status.success() {
        bail!(
            "`ip {}` failed: {}",
            args.join(" "),
            String::from_utf8_lossy(&o.stderr).trim()
        );
    }
    Ok(())
}

impl TwoHosts {
    /// Why two namespaces cannot be made on this machine, or `None` if they can.
    pub fn unavailable() -> Option<String> {
        let uid = Command::new("id").arg("-u").output().ok()?;
        if String::from_utf8_lossy(&uid.stdout).trim() != "0" {
            return Some("network namespaces need root (CI runs as root)".into());
        }
        match Command::new("ip").arg("-V").output() {
            Ok(o) if o.status.success() => None,
            _ => Some("the `ip` tool (iproute2) is not installed".into()),
        }
    }

    /// Creates the namespaces `gannet-a-<tag>` and `gannet-b-<tag>`, the link between them
    /// and addresses 10.231.N.1 (A) and 10.231.N.2 (B), with N from `tag`.
    pub fn create(tag: u32) -> Result<Self> {
        let n = tag % 250 + 1;
        let h = Self {
            a: format!("gannet-a-{tag}"),
            b: format!("gannet-b-{tag}"),
            link_a: format!("gva{}", tag % 100_000),
            link_b: format!("gvb{}", tag % 100_000),
            addr_a: format!("10.231.{n}.1"),
            addr_b: format!("10.231.{n}.2"),
        };
        // Leftovers of an earlier run with the same tag go first.
        let _ = ip(&["netns", "del", &h.a]);
        let _ = ip(&["netns", "del", &h.b]);
        ip(&["netns", "add", &h.a])?;
        ip(&["netns", "add", &h.b])?;
        ip(&[
            "link", "add", &h.link_a, "type", "veth", "peer", "name", &h.link_b,
        ])?;
        ip(&["link", "set", &h.link_a, "netns", &h.a])?;
        ip(&["link", "set", &h.link_b, "netns", &h.b])?;
        for (ns, link, addr) in [(&h.a, &h.link_a, &h.addr_a), (&h.b, &h.link_b, &h.addr_b)] {
            ip(&["-n", ns, "addr", "add", &format!("{addr}/24"), "dev", link])?;
            ip(&["-n", ns, "link", "set", link, "up"])?;
            ip(&["-n", ns, "link", "set", "lo", "up"])?;
        }
        Ok(h)
    }

    /// `program args` to run inside namespace `ns`.
    pub fn command(ns: &str, program: &std::path::Path) -> Command {
        let mut c = Command::new("ip");
        c.args(["netns", "exec", ns]).arg(program);
        c
    }

    /// Takes host B's end of the link down (`up = false`) or back up.
    pub fn set_link_b(&self, up: bool) -> Result<()> {
        ip(&[
            "-n",
            &self.b,
            "link",
            "set",
            &self.link_b,
            if up { "up" } else { "down" },
        ])
    }
}

impl Drop for TwoHosts {
    fn drop(&mut self) {
        // Deleting a namespace deletes its end of the veth pair, and with it the pair.
        for ns in [&self.a, &self.b] {
            if let Err(e) = ip(&["netns", "del", ns]) {
                eprintln!("could not delete network namespace {ns}: {e}");
            }
        }
    }
}
