//! `hrc-station serve`: its arguments and its call.

use crate::serve::{serve, Site};
use anyhow::{Context, Result};
use std::io::Write;
use std::net::TcpListener;
use std::path::PathBuf;
use std::sync::Arc;

/// Arguments of `serve`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// TCP port on 127.0.0.1 (0 = any free port; the chosen one is printed).
    #[arg(long, default_value_t = 8080)]
    port: u16,
    /// Directory to serve.
    #[arg(long, default_value = "www")]
    root: PathBuf,
    /// Do not render the synthetic tour for `/synthetic/tour.y4m`.
    #[arg(long)]
    no_synthetic: bool,
}

/// Runs `serve`: prints `serving DIR at http://127.0.0.1:PORT/` once listening.
pub fn run(args: Args) -> Result<()> {
    let site = Arc::new(Site::new(&args.root, !args.no_synthetic)?);
    let listener = TcpListener::bind(("127.0.0.1", args.port))
        .with_context(|| format!("binding 127.0.0.1:{}", args.port))?;
    let addr = listener.local_addr()?;
    println!("serving {} at http://{addr}/", site.root().display());
    std::io::stdout().flush()?;
    serve(listener, site)
}
