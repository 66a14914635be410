//! The front door on `foxglove.port`: the `foxglove` crate's server (0.30) answers every
//! request that is not a WebSocket upgrade with 400 and has no hook to serve anything
//! else, so this listener reads each request's head and either passes the connection,
//! bytes untouched, to the SDK's server on an internal loopback port (a WebSocket
//! upgrade: Foxglove, the page's socket) or answers it itself: the page at `/`, the URDF
//! at `/robot.urdf` (for Foxglove's URDF layer by URL), 404 else. One port for the user.
//!
//! Bounded: at most [`MAX_CONNECTIONS`] at once (more are closed at once), a request head
//! of at most [`MAX_HEAD`] bytes read within [`HEAD_TIMEOUT`].

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::Semaphore;

/// Connections served at once (page loads and WebSocket clients together).
pub const MAX_CONNECTIONS: usize = 64;
/// Longest request head read [bytes].
pub const MAX_HEAD: usize = 16 * 1024;
/// Time a client has to send its request head.
pub const HEAD_TIMEOUT: Duration = Duration::from_secs(5);

/// What a request head asks for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Route {
    /// A WebSocket upgrade: to the SDK's server.
    WebSocket,
    /// A plain GET (or HEAD) of this path.
    Get { path: String, head_only: bool },
    /// Anything else (another method, a malformed head).
    Bad,
}

/// The route of a complete request head (`GET / HTTP/1.1\r\n...\r\n\r\n`).
pub fn route(head: &[u8]) -> Route {
    let Ok(text) = std::str::from_utf8(head) else {
        return Route::Bad;
    };
    let mut lines = text.split("\r\n");
    let mut first = lines.next().unwrap_or("").split(' ');
    let (method, path) = (first.next().unwrap_or(""), first.next().unwrap_or(""));
    let upgrade = lines.any(|l| {
        l.split_once(':').is_some_and(|(k, v)| {
            k.trim().eq_ignore_ascii_case("upgrade") && v.trim().eq_ignore_ascii_case("websocket")
        })
    });
    match method {
        "GET" if upgrade => Route::WebSocket,
        "GET" | "HEAD" if path.starts_with('/') => Route::Get {
            path: path.split('?').next().unwrap_or("/").to_string(),
            head_only: method == "HEAD",
        },
        _ => Route::Bad,
    }
}

/// What the front door serves besides the WebSocket.
#[derive(Debug)]
pub struct Site {
    pub page: &'static str,
    pub urdf: String,
}

fn response(status: &str, kind: &str, body: &[u8], head_only: bool) -> Vec<u8> {
    let mut out = format!(
        "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\n\
         Cache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\nConnection: close\r\n\r\n",
        body.len()
    )
    .into_bytes();
    if !head_only {
        out.extend_from_slice(body);
    }
    out
}

/// The answer to a plain request.
pub fn answer(site: &Site, route: &Route) -> Vec<u8> {
    match route {
        Route::Get { path, head_only } => match path.as_str() {
            "/" | "/index.html" => response(
                "200 OK",
                "text/html; charset=utf-8",
                site.page.as_bytes(),
                *head_only,
            ),
            "/robot.urdf" => response(
                "200 OK",
                "application/xml; charset=utf-8",
                site.urdf.as_bytes(),
                *head_only,
            ),
            _ => response("404 Not Found", "text/plain", b"not found\n", *head_only),
        },
        _ => response("400 Bad Request", "text/plain", b"bad request\n", false),
    }
}

/// Reads until the end of the request head; `None` on EOF, a head too long, or timeout.
async fn read_head(stream: &mut TcpStream) -> Option<Vec<u8>> {
    let mut buf = Vec::with_capacity(1024);
    let read = async {
        let mut chunk = [0u8; 2048];
        loop {
            let n = stream.read(&mut chunk).await.ok()?;
            if n == 0 {
                return None;
            }
            buf.extend_from_slice(&chunk[..n]);
            if buf.windows(4).any(|w| w == b"\r\n\r\n") {
                return Some(());
            }
            if buf.len() > MAX_HEAD {
                return None;
            }
        }
    };
    tokio::time::timeout(HEAD_TIMEOUT, read).await.ok()??;
    Some(buf)
}

async fn serve_one(mut stream: TcpStream, inner: SocketAddr, site: Arc<Site>) {
    let Some(head) = read_head(&mut stream).await else {
        return;
    };
    let r = route(&head);
    if r != Route::WebSocket {
        let _ = stream.write_all(&answer(&site, &r)).await;
        let _ = stream.shutdown().await;
        return;
    }
    let Ok(mut upstream) = TcpStream::connect(inner).await else {
        return;
    };
    let _ = stream.set_nodelay(true);
    let _ = upstream.set_nodelay(true);
    if upstream.write_all(&head).await.is_ok() {
        let _ = tokio::io::copy_bidirectional(&mut stream, &mut upstream).await;
    }
}

/// Accepts on `listener` for ever, routing to the SDK's server at `inner`.
pub async fn front_door(listener: TcpListener, inner: SocketAddr, site: Arc<Site>) {
    let slots = Arc::new(Semaphore::new(MAX_CONNECTIONS));
    loop {
        let Ok((stream, _peer)) = listener.accept().await else {
            // Out of file descriptors and the like: wait rather than spin.
            tokio::time::sleep(Duration::from_millis(50)).await;
            continue;
        };
        let Ok(permit) = slots.clone().try_acquire_owned() else {
            drop(stream); // full: closed at once
            continue;
        };
        let site = site.clone();
        tokio::spawn(async move {
            serve_one(stream, inner, site).await;
            drop(permit);
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn upgrades_go_to_the_websocket_and_gets_are_answered() {
        let ws = b"GET / HTTP/1.1\r\nHost: x\r\nUpgrade: WebSocket\r\nConnection: Upgrade\r\n\r\n";
        assert_eq!(route(ws), Route::WebSocket);
        let page = b"GET /?x=1 HTTP/1.1\r\nHost: x\r\n\r\n";
        assert_eq!(
            route(page),
            Route::Get {
                path: "/".into(),
                head_only: false
            }
        );
        assert_eq!(route(b"POST / HTTP/1.1\r\n\r\n"), Route::Bad);
        assert_eq!(route(b"GET nopath HTTP/1.1\r\n\r\n"), Route::Bad);
        assert_eq!(route(&[0xff, 0xfe, b'\r', b'\n']), Route::Bad);
    }

    #[test]
    fn the_page_the_urdf_and_a_404() {
        let site = Site {
            page: "<html>page</html>",
            urdf: "<robot/>".into(),
        };
        let get = |p: &str| {
            String::from_utf8(answer(
                &site,
                &Route::Get {
                    path: p.into(),
                    head_only: false,
                },
            ))
            .unwrap()
        };
        let page = get("/");
        assert!(page.starts_with("HTTP/1.1 200 OK\r\n") && page.ends_with("<html>page</html>"));
        assert!(page.contains("Content-Length: 17\r\n"));
        assert!(get("/robot.urdf").ends_with("<robot/>"));
        assert!(get("/etc/passwd").starts_with("HTTP/1.1 404"));
        let head = answer(
            &site,
            &Route::Get {
                path: "/".into(),
                head_only: true,
            },
        );
        assert!(String::from_utf8(head).unwrap().ends_with("\r\n\r\n"));
    }
}
