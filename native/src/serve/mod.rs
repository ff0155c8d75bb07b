//! `hrc-station serve`: a small static HTTP/1.1 server for the training page (www/) on the
//! loopback interface, on `std::net` and one thread per connection.
//!
//! It answers GET and HEAD with the file under the root (a directory gives its index.html),
//! with the MIME types browsers insist on for modules (`text/javascript`) and streaming wasm
//! compilation (`application/wasm`). Request paths are percent-decoded, `..` segments are
//! refused and the resolved file must still lie inside the canonical root (no escape through
//! symlinks either). Everything else is a 4xx with a short text body.
//!
//! `/synthetic/tour.y4m` is the page's no-camera fallback: the 14 poses rendered by
//! `hrc_core::synth` (see [`crate::serve::video`]). A file of that name under the root wins;
//! otherwise the server renders the tour once, on the first request, into memory. (The wasm
//! module exports no renderer, so the page cannot draw these frames itself.)

pub mod video;
use anyhow::{Context, Result};
use hrc_core::pose::Pose;
use hrc_core::synth::Difficulty;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};
use std::time::Duration;

/// URL path of the synthetic no-camera tour.
pub const SYNTHETIC_PATH: &str = "/synthetic/tour.y4m";

/// Largest request head (request line + headers) accepted.
const MAX_HEAD: usize = 16 * 1024;

/// What the server serves.
#[derive(Debug)]
pub struct Site {
    root: PathBuf,
    synthetic: bool,
    tour: OnceLock<Result<Vec<u8>, String>>,
}

impl Site {
    /// A site serving the directory `root` (canonicalised here).
    pub fn new(root: &Path, synthetic: bool) -> Result<Site> {
        let root = root
            .canonicalize()
            .with_context(|| format!("serving root {}", root.display()))?;
        if !root.is_dir() {
            anyhow::bail!("serving root {} is not a directory", root.display());
        }
        Ok(Site {
            root,
            synthetic,
            tour: OnceLock::new(),
        })
    }

    /// The canonical root.
    #[must_use]
    pub fn root(&self) -> &Path {
        &self.root
    }

    fn tour(&self) -> &Result<Vec<u8>, String> {
        self.tour
            .get_or_init(|| render_tour().map_err(|e| format!("{e:#}")))
    }
}

/// The no-camera tour: every pose in table order, 2 s each with the hand out of the frame
/// between poses, 320 × 240 at 2 fps, a clean scene.
pub fn render_tour() -> Result<Vec<u8>> {
    let (w, h, fps) = (320, 240, 2);
    let segs = video::plan(&Pose::ALL, w, h, fps, 2.0, 0.5, 11, Difficulty::Clean);
    let mut out = Vec::new();
    video::write_y4m(&mut out, &segs, w, h, fps, false)?;
    Ok(out)
}

/// The Content-Type for a file name.
#[must_use]
pub fn mime_type(path: &Path) -> &'static str {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("html" | "htm") => "text/html; charset=utf-8",
        Some("js" | "mjs") => "text/javascript; charset=utf-8",
        Some("css") => "text/css; charset=utf-8",
        Some("json" | "map") => "application/json",
        Some("wasm") => "application/wasm",
        Some("svg") => "image/svg+xml",
        Some("png") => "image/png",
        Some("jpg" | "jpeg") => "image/jpeg",
        Some("gif") => "image/gif",
        Some("webp") => "image/webp",
        Some("ico") => "image/x-icon",
        Some("txt" | "md") => "text/plain; charset=utf-8",
        Some("woff2") => "font/woff2",
        Some("y4m") => "video/x-yuv4mpeg",
        _ => "application/octet-stream",
    }
}

/// Why a request path cannot name a file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PathError {
    /// Not an absolute path, bad percent-encoding, not UTF-8, or a NUL / backslash.
    Malformed,
    /// A `..` segment.
    Traversal,
}

/// Percent-decodes a URL path (without query) into its segments; `.` and empty segments
/// are dropped, `..` is refused.
pub fn path_segments(url_path: &str) -> Result<Vec<String>, PathError> {
    if !url_path.starts_with('/') {
        return Err(PathError::Malformed);
    }
    let mut out = Vec::new();
    for raw in url_path.split('/') {
        let seg = percent_decode(raw).ok_or(PathError::Malformed)?;
        if seg.contains(['/', '\\', '\0']) {
            return Err(PathError::Malformed);
        }
        match seg.as_str() {
            "" | "." => {}
            ".." => return Err(PathError::Traversal),
            _ => out.push(seg),
        }
    }
    Ok(out)
}

fn percent_decode(s: &str) -> Option<String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = s.get(i + 1..i + 3)?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// A parsed request head.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Head {
    method: String,
    target: String,
    http10: bool,
    close: bool,
    keep_alive: bool,
    body_len: u64,
}

/// Reads one request head; `Ok(None)` at a clean end of the connection.
fn read_head<R: BufRead>(r: &mut R) -> std::io::Result<Option<Result<Head, u16>>> {
    let mut lines = Vec::new();
    let mut total = 0usize;
    loop {
        let mut line = Vec::new();
        let n = r
            .by_ref()
            .take(MAX_HEAD as u64 + 1)
            .read_until(b'\n', &mut line)?;
        if n == 0 {
            return Ok(if lines.is_empty() {
                None
            } else {
                Some(Err(400))
            });
        }
        total += n;
        if total > MAX_HEAD {
            return Ok(Some(Err(431)));
        }
        let text = String::from_utf8_lossy(&line).trim_end().to_string();
        if text.is_empty() {
            if lines.is_empty() {
                continue; // tolerated: a stray CRLF before a request
            }
            break;
        }
        lines.push(text);
    }
    let mut parts = lines[0].split(' ');
    let (Some(method), Some(target), Some(version), None) =
        (parts.next(), parts.next(), parts.next(), parts.next())
    else {
        return Ok(Some(Err(400)));
    };
    let http10 = match version {
        "HTTP/1.1" => false,
        "HTTP/1.0" => true,
        _ => return Ok(Some(Err(505))),
    };
    let mut head = Head {
        method: method.to_string(),
        target: target.to_string(),
        http10,
        close: false,
        keep_alive: false,
        body_len: 0,
    };
    for l in &lines[1..] {
        let Some((name, value)) = l.split_once(':') else {
            return Ok(Some(Err(400)));
        };
        let value = value.trim();
        match name.trim().to_ascii_lowercase().as_str() {
            "connection" => {
                let v = value.to_ascii_lowercase();
                head.close |= v.contains("close");
                head.keep_alive |= v.contains("keep-alive");
            }
            "content-length" => match value.parse() {
                Ok(n) => head.body_len = n,
                Err(_) => return Ok(Some(Err(400))),
            },
            "transfer-encoding" => return Ok(Some(Err(501))),
            _ => {}
        }
    }
    Ok(Some(Ok(head)))
}

fn reason(status: u16) -> &'static str {
    match status {
        200 => "OK",
        301 => "Moved Permanently",
        400 => "Bad Request",
        403 => "Forbidden",
        404 => "Not Found",
        405 => "Method Not Allowed",
        413 => "Payload Too Large",
        431 => "Request Header Fields Too Large",
        500 => "Internal Server Error",
        501 => "Not Implemented",
        505 => "HTTP Version Not Supported",
        _ => "Error",
    }
}

/// A response: status, extra headers and body.
struct Response {
    status: u16,
    content_type: &'static str,
    headers: Vec<(&'static str, String)>,
    body: Body,
}

enum Body {
    Bytes(Vec<u8>),
    File(std::fs::File, u64),
}

impl Response {
    fn error(status: u16, text: &str) -> Response {
        Response {
            status,
            content_type: "text/plain; charset=utf-8",
            headers: Vec::new(),
            body: Body::Bytes(format!("{status} {}: {text}\n", reason(status)).into_bytes()),
        }
    }

    fn len(&self) -> u64 {
        match &self.body {
            Body::Bytes(b) => b.len() as u64,
            Body::File(_, n) => *n,
        }
    }
}

/// The response to `method` `target`.
fn respond(site: &Site, method: &str, target: &str) -> Response {
    if method != "GET" && method != "HEAD" {
        let mut r = Response::error(405, "only GET and HEAD");
        r.headers.push(("Allow", String::from("GET, HEAD")));
        return r;
    }
    let path = target.split(['?', '#']).next().unwrap_or("");
    let segs = match path_segments(path) {
        Ok(s) => s,
        Err(PathError::Traversal) => return Response::error(403, "path leaves the root"),
        Err(PathError::Malformed) => return Response::error(400, "malformed path"),
    };
    let mut file = site.root.clone();
    for s in &segs {
        file.push(s);
    }
    let resolved = match file.canonicalize() {
        Ok(p) => p,
        Err(_) if site.synthetic && path == SYNTHETIC_PATH => {
            return match site.tour() {
                Ok(bytes) => Response {
                    status: 200,
                    content_type: "video/x-yuv4mpeg",
                    headers: Vec::new(),
                    body: Body::Bytes(bytes.clone()),
                },
                Err(e) => Response::error(500, e),
            };
        }
        Err(_) => return Response::error(404, path),
    };
    if !resolved.starts_with(&site.root) {
        return Response::error(403, "path leaves the root");
    }
    let resolved = if resolved.is_dir() {
        if !path.ends_with('/') {
            // Relative URLs in an index page need the trailing slash.
            let mut r = Response::error(301, "moved");
            r.headers.push(("Location", format!("{path}/")));
            return r;
        }
        resolved.join("index.html")
    } else {
        resolved
    };
    let Ok(f) = std::fs::File::open(&resolved) else {
        return Response::error(404, path);
    };
    let len = match f.metadata() {
        Ok(m) if m.is_file() => m.len(),
        _ => return Response::error(404, path),
    };
    Response {
        status: 200,
        content_type: mime_type(&resolved),
        headers: Vec::new(),
        body: Body::File(f, len),
    }
}

fn write_response<W: Write>(
    w: &mut W,
    resp: Response,
    head_only: bool,
    close: bool,
) -> std::io::Result<()> {
    let mut h = format!(
        "HTTP/1.1 {} {}\r\nContent-Type: {}\r\nContent-Length: {}\r\nCache-Control: no-cache\r\n\
         X-Content-Type-Options: nosniff\r\nConnection: {}\r\n",
        resp.status,
        reason(resp.status),
        resp.content_type,
        resp.len(),
        if close { "close" } else { "keep-alive" }
    );
    for (k, v) in &resp.headers {
        h.push_str(&format!("{k}: {v}\r\n"));
    }
    h.push_str("\r\n");
    w.write_all(h.as_bytes())?;
    if !head_only {
        match resp.body {
            Body::Bytes(b) => w.write_all(&b)?,
            Body::File(f, n) => {
                std::io::copy(&mut f.take(n), w)?;
            }
        }
    }
    w.flush()
}

/// Serves one connection until it closes, errs or idles out.
fn handle(site: &Site, stream: TcpStream) -> std::io::Result<()> {
    stream.set_read_timeout(Some(Duration::from_secs(10)))?;
    stream.set_nodelay(true)?;
    let mut reader = BufReader::new(stream.try_clone()?);
    let mut writer = std::io::BufWriter::new(stream);
    loop {
        let head = match read_head(&mut reader)? {
            None => return Ok(()),
            Some(Err(status)) => {
                let r = Response::error(status, "bad request");
                return write_response(&mut writer, r, false, true);
            }
            Some(Ok(h)) => h,
        };
        // Request bodies are not used: a body closes the connection instead of being read.
        let close = head.close || (head.http10 && !head.keep_alive) || head.body_len > 0;
        let resp = respond(site, &head.method, &head.target);
        write_response(&mut writer, resp, head.method == "HEAD", close)?;
        if close {
            return Ok(());
        }
    }
}

/// Accepts connections on `listener` forever, one thread each.
pub fn serve(listener: TcpListener, site: Arc<Site>) -> Result<()> {
    for stream in listener.incoming() {
        let Ok(stream) = stream else { continue };
        let site = Arc::clone(&site);
        std::thread::spawn(move || {
            // A client that goes away mid-response is its own business.
            let _ = handle(&site, stream);
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicU32, Ordering};

    fn temp_root() -> PathBuf {
        static N: AtomicU32 = AtomicU32::new(0);
        let d = std::env::temp_dir().join(format!(
            "hrc-serve-test-{}-{}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        let www = d.join("www");
        std::fs::create_dir_all(www.join("pkg")).unwrap();
        std::fs::create_dir_all(www.join("sub")).unwrap();
        std::fs::write(www.join("index.html"), "<!doctype html><p>hi</p>").unwrap();
        std::fs::write(www.join("app.js"), "export const x = 1;").unwrap();
        std::fs::write(www.join("pkg/m_bg.wasm"), b"\0asm\x01\0\0\0").unwrap();
        std::fs::write(www.join("sub/index.html"), "sub").unwrap();
        std::fs::write(www.join("a b.txt"), "space").unwrap();
        std::fs::write(d.join("secret.txt"), "outside").unwrap();
        #[cfg(unix)]
        std::os::unix::fs::symlink(d.join("secret.txt"), www.join("link.txt")).unwrap();
        www
    }

    fn start(root: &Path) -> std::net::SocketAddr {
        let site = Arc::new(Site::new(root, true).unwrap());
        let l = TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = l.local_addr().unwrap();
        std::thread::spawn(move || serve(l, site));
        addr
    }

    /// Sends `req` raw, reads to the end of the connection.
    fn raw(addr: std::net::SocketAddr, req: &str) -> String {
        let mut s = TcpStream::connect(addr).unwrap();
        s.write_all(req.as_bytes()).unwrap();
        let mut out = Vec::new();
        s.read_to_end(&mut out).unwrap();
        String::from_utf8_lossy(&out).into_owned()
    }

    fn get(addr: std::net::SocketAddr, path: &str) -> String {
        raw(
            addr,
            &format!("GET {path} HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n"),
        )
    }

    #[test]
    fn segments_decode_and_refuse_traversal() {
        assert_eq!(path_segments("/a/./b//c").unwrap(), ["a", "b", "c"]);
        assert_eq!(path_segments("/a%20b.txt").unwrap(), ["a b.txt"]);
        assert_eq!(path_segments("/../x"), Err(PathError::Traversal));
        assert_eq!(path_segments("/a/%2e%2E/x"), Err(PathError::Traversal));
        assert_eq!(path_segments("/a%2f..%2fb"), Err(PathError::Malformed));
        assert_eq!(path_segments("/a%5c..%5cb"), Err(PathError::Malformed));
        assert_eq!(path_segments("/a%00"), Err(PathError::Malformed));
        assert_eq!(path_segments("/bad%zz"), Err(PathError::Malformed));
        assert_eq!(path_segments("/bad%f"), Err(PathError::Malformed));
        assert_eq!(path_segments("/%ff"), Err(PathError::Malformed));
        assert_eq!(path_segments("relative"), Err(PathError::Malformed));
    }

    #[test]
    fn mime_types() {
        assert_eq!(mime_type(Path::new("x/m_bg.wasm")), "application/wasm");
        assert_eq!(
            mime_type(Path::new("a.JS")),
            "text/javascript; charset=utf-8"
        );
        assert_eq!(
            mime_type(Path::new("a.mjs")),
            "text/javascript; charset=utf-8"
        );
        assert_eq!(
            mime_type(Path::new("index.html")),
            "text/html; charset=utf-8"
        );
        assert_eq!(mime_type(Path::new("s.css")), "text/css; charset=utf-8");
        assert_eq!(mime_type(Path::new("noext")), "application/octet-stream");
    }

    #[test]
    fn serves_files_with_types_and_refuses_the_rest() {
        let root = temp_root();
        let addr = start(&root);
        let r = get(addr, "/");
        assert!(r.starts_with("HTTP/1.1 200 OK\r\n"), "{r}");
        assert!(r.contains("Content-Type: text/html; charset=utf-8\r\n"));
        assert!(r.contains("Content-Length: 24\r\n"));
        assert!(r.ends_with("<!doctype html><p>hi</p>"));
        let r = get(addr, "/app.js?v=2");
        assert!(
            r.contains("Content-Type: text/javascript; charset=utf-8\r\n"),
            "{r}"
        );
        let r = get(addr, "/pkg/m_bg.wasm");
        assert!(r.contains("Content-Type: application/wasm\r\n"), "{r}");
        assert!(r.contains("Content-Length: 8\r\n"));
        assert!(get(addr, "/a%20b.txt").ends_with("space"));
        assert!(get(addr, "/missing.js").starts_with("HTTP/1.1 404 "));
        assert!(get(addr, "/../secret.txt").starts_with("HTTP/1.1 403 "));
        assert!(get(addr, "/%2e%2e/secret.txt").starts_with("HTTP/1.1 403 "));
        let r = get(addr, "/link.txt");
        assert!(
            r.starts_with("HTTP/1.1 403 ") && !r.contains("outside"),
            "{r}"
        );
        let r = get(addr, "/sub");
        assert!(r.starts_with("HTTP/1.1 301 ") && r.contains("Location: /sub/\r\n"));
        assert!(get(addr, "/sub/").ends_with("sub"));
        let r = raw(addr, "POST / HTTP/1.1\r\nContent-Length: 2\r\n\r\nhi");
        assert!(r.starts_with("HTTP/1.1 405 ") && r.contains("Allow: GET, HEAD"));
        let r = raw(addr, "HEAD /app.js HTTP/1.1\r\nConnection: close\r\n\r\n");
        assert!(
            r.contains("Content-Length: 19\r\n") && r.ends_with("\r\n\r\n"),
            "{r}"
        );
        assert!(raw(addr, "nonsense\r\n\r\n").starts_with("HTTP/1.1 400 "));
        assert!(raw(addr, "GET / HTTP/2.0\r\n\r\n").starts_with("HTTP/1.1 505 "));
        let big = format!("GET / HTTP/1.1\r\nX: {}\r\n\r\n", "a".repeat(MAX_HEAD));
        assert!(raw(addr, &big).starts_with("HTTP/1.1 431 "));
        let _ = std::fs::remove_dir_all(root.parent().unwrap());
    }

    #[test]
    fn keeps_the_connection_alive() {
        let root = temp_root();
        let addr = start(&root);
        // Two requests on one connection (HTTP/1.1 default), then one that closes.
        let r = raw(
            addr,
            "GET /app.js HTTP/1.1\r\n\r\nGET /a%20b.txt HTTP/1.1\r\n\r\nGET /sub/ HTTP/1.1\r\nConnection: close\r\n\r\n",
        );
        assert_eq!(r.matches("HTTP/1.1 200 OK").count(), 3, "{r}");
        assert!(r.ends_with("sub"));
        let _ = std::fs::remove_dir_all(root.parent().unwrap());
    }

    #[test]
    fn tour_is_a_y4m_of_all_poses() {
        let tour = render_tour().unwrap();
        let header = video::y4m_header(320, 240, 2);
        assert!(tour.starts_with(header.as_bytes()));
        let per = 6 + 320 * 240 * 3 / 2;
        // 14 poses × 2 s at 2 fps, 15 one-frame gaps.
        assert_eq!(tour.len(), header.len() + (14 * 4 + 15) * per);
    }
}
