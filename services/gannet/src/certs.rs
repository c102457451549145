//! `gannet certs`: a development certificate authority and one certificate per identity of
//! the loop (the router, each service, and a read-only monitor), for mutual TLS. Each
//! certificate's common name is its identity, which the router's access control matches.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use rcgen::{
    BasicConstraints, CertificateParams, DnType, ExtendedKeyUsagePurpose, IsCa, Issuer, KeyPair,
    KeyUsagePurpose,
};

use gannet_schema::SERVICES;

/// The identities a certificate is made for: the router, the services, and the monitor (which
/// may read everything and publish nothing).
pub fn identities() -> Vec<&'static str> {
    std::iter::once("router")
        .chain(SERVICES)
        .chain(std::iter::once("monitor"))
        .collect()
}

#[derive(Debug, Clone, clap::Args)]
pub struct CertsArgs {
    /// The folder to write ca.pem, ca.key and IDENTITY.pem, IDENTITY.key into (identities:
    /// router, plant, vision, controller, learner, experiment, monitor).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Host names or addresses the certificates are valid for, beside localhost and
    /// 127.0.0.1: the router's host as the others connect to it (comma-separated).
    #[arg(long, value_delimiter = ',', value_name = "HOST")]
    pub hosts: Vec<String>,
    /// Where the services reach the router, HOST:PORT (HOST is added to the certificates'
    /// names). The router listens on loopback when HOST is this machine, on every interface
    /// otherwise.
    #[arg(long, value_name = "HOST:PORT", default_value = "localhost:7447")]
    pub router: String,
    /// Years the certificates are valid, from now.
    #[arg(long, default_value_t = 2)]
    pub years: u16,
    /// Overwrite certificates and keys already in the folder.
    #[arg(long)]
    pub force: bool,
}

pub use crate::secure::files;

pub fn certs(a: CertsArgs) -> Result<()> {
    let (host, port) = crate::procs::host_port("--router", &a.router)?;
    let made = deployment(&a.out, &a.hosts, (host, port), a.years, a.force)?;
    println!(
        "{:<11} {:<36} {:<36} zenoh configuration",
        "identity", "certificate", "private key (0600)"
    );
    for m in &made.files {
        println!(
            "{:<11} {:<36} {:<36} {}",
            m.identity,
            m.cert.display(),
            m.key.display(),
            m.config
                .as_ref()
                .map_or(String::new(), |c| c.display().to_string())
        );
    }
    println!(
        "the router listens on {}, the others connect to {}; keep {} (the authority's key) \
         off the hosts that only run services",
        made.listen,
        made.connect,
        files(&a.out, "ca").1.display()
    );
    Ok(())
}

/// One identity's files.
#[derive(Debug, Clone)]
pub struct Made {
    pub identity: String,
    pub cert: PathBuf,
    pub key: PathBuf,
    /// Its Zenoh configuration (none for the authority).
    pub config: Option<PathBuf>,
}

/// A secure deployment's files, and where its router listens and is reached.
#[derive(Debug, Clone)]
pub struct Deployment {
    pub files: Vec<Made>,
    pub listen: String,
    pub connect: String,
}

/// The certificates of [`make`], plus each identity's Zenoh configuration: the services reach
/// the router at `router` (host, port), which listens on loopback when the host is this
/// machine and on every interface otherwise; the host is added to the certificates' names.
pub fn deployment(
    dir: &Path,
    hosts: &[String],
    (host, port): (&str, u16),
    years: u16,
    force: bool,
) -> Result<Deployment> {
    let mut hosts = hosts.to_vec();
    if !["localhost", "127.0.0.1"].contains(&host) && !hosts.iter().any(|h| h == host) {
        hosts.push(host.to_string());
    }
    let written = make(dir, &hosts, years, force)?;
    let connect = format!("tls/{host}:{port}");
    let listen = match gannet_bus::exposure::exposure(&connect) {
        gannet_bus::exposure::Exposure::Loopback => format!("tls/127.0.0.1:{port}"),
        _ => format!("tls/0.0.0.0:{port}"),
    };
    let mut files = Vec::new();
    for (identity, cert, key) in written {
        let mut config = None;
        if identity != "ca" {
            let v = if identity == "router" {
                crate::secure::router(dir, std::slice::from_ref(&listen))
            } else {
                crate::secure::client(dir, &identity, std::slice::from_ref(&connect))
            };
            let path = dir.join(format!("{identity}.json5"));
            write(
                &path,
                (serde_json::to_string_pretty(&v)? + "\n").as_bytes(),
                false,
            )?;
            config = Some(path);
        }
        files.push(Made {
            identity,
            cert,
            key,
            config,
        });
    }
    Ok(Deployment {
        files,
        listen,
        connect,
    })
}

/// Writes the authority and every identity's certificate into `dir`; refuses to overwrite
/// any of them unless `force`. Returns (identity, certificate, key) of each, the authority
/// first.
pub fn make(
    dir: &Path,
    hosts: &[String],
    years: u16,
    force: bool,
) -> Result<Vec<(String, PathBuf, PathBuf)>> {
    let all: Vec<&str> = std::iter::once("ca").chain(identities()).collect();
    if !force {
        let there: Vec<String> = all
            .iter()
            .flat_map(|id| {
                let (c, k) = files(dir, id);
                [c, k]
            })
            .filter(|p| p.exists())
            .map(|p| p.display().to_string())
            .collect();
        if let Some(first) = there.first() {
            bail!(
                "{} already holds {} of the certificates and keys ({first}, …): give --force \
                 to overwrite them",
                dir.display(),
                there.len()
            );
        }
    }
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let now = time::OffsetDateTime::now_utc();
    let valid = |p: &mut CertificateParams| {
        // A day back, for clocks that differ a little between hosts.
        p.not_before = now - time::Duration::days(1);
        p.not_after = now + time::Duration::days(365 * i64::from(years.max(1)));
    };
    let ca_key = KeyPair::generate().context("making the authority's key")?;
    let mut ca = CertificateParams::default();
    ca.distinguished_name
        .push(DnType::CommonName, "gannet development CA");
    ca.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
    ca.key_usages = vec![
        KeyUsagePurpose::KeyCertSign,
        KeyUsagePurpose::CrlSign,
        KeyUsagePurpose::DigitalSignature,
    ];
    valid(&mut ca);
    let ca_cert = ca
        .self_signed(&ca_key)
        .context("signing the authority's certificate")?;
    let mut out = Vec::new();
    let (c, k) = files(dir, "ca");
    write(&c, ca_cert.pem().as_bytes(), false)?;
    write(&k, ca_key.serialize_pem().as_bytes(), true)?;
    out.push(("ca".to_string(), c, k));
    let issuer = Issuer::new(ca, &ca_key);
    let names: Vec<String> = ["localhost".to_string(), "127.0.0.1".to_string()]
        .into_iter()
        .chain(hosts.iter().cloned())
        .collect();
    for id in identities() {
        let key = KeyPair::generate().with_context(|| format!("making {id}'s key"))?;
        let mut p = CertificateParams::new(names.clone())
            .with_context(|| format!("--hosts {}: not host names or addresses", hosts.join(",")))?;
        p.distinguished_name.push(DnType::CommonName, id);
        p.extended_key_usages = vec![
            ExtendedKeyUsagePurpose::ServerAuth,
            ExtendedKeyUsagePurpose::ClientAuth,
        ];
        p.key_usages = vec![KeyUsagePurpose::DigitalSignature];
        valid(&mut p);
        let cert = p
            .signed_by(&key, &issuer)
            .with_context(|| format!("signing {id}'s certificate"))?;
        let (c, k) = files(dir, id);
        write(&c, cert.pem().as_bytes(), false)?;
        write(&k, key.serialize_pem().as_bytes(), true)?;
        out.push((id.to_string(), c, k));
    }
    Ok(out)
}

/// Writes `bytes` to `path`, readable by its owner only when `private`.
fn write(path: &Path, bytes: &[u8], private: bool) -> Result<()> {
    let mut o = std::fs::OpenOptions::new();
    o.write(true).create(true).truncate(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt as _;
        o.mode(if private { 0o600 } else { 0o644 });
    }
    let mut f = o
        .open(path)
        .with_context(|| format!("writing {}", path.display()))?;
    #[cfg(unix)]
    if private {
        // An existing file (--force) keeps its mode through open: set it.
        use std::os::unix::fs::PermissionsExt as _;
        f.set_permissions(std::fs::Permissions::from_mode(0o600))
            .with_context(|| format!("restricting {}", path.display()))?;
    }
    f.write_all(bytes)
        .with_context(|| format!("writing {}", path.display()))
}
