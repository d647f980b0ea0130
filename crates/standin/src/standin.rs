//! The running stand-in: binds the two ports (the services, and the
//! Hugging Face CDN on another origin), loads the fixtures, serves each
//! connection on its own thread, and is how a test drives it (faults,
//! modes, counts) until it is dropped.

use std::collections::HashMap;
use std::io;
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use crate::admission::Admission;
use crate::fault::Fault;
use crate::fixtures::Data;
use crate::modes::Modes;
use crate::options::Options;
use crate::server::serve_connection;
use crate::service::Service;
use crate::state::State;
use crate::urls::{service_urls, ServiceUrls};

/// A running stand-in server; stops when dropped.
pub struct StandIn {
    addr: SocketAddr,
    state: Arc<State>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    cdn: (SocketAddr, Option<JoinHandle<()>>),
}

impl StandIn {
    /// Loads the fixtures and starts serving.
    pub fn start(options: Options) -> io::Result<StandIn> {
        let listener = TcpListener::bind(("127.0.0.1", options.port))?;
        let addr = listener.local_addr()?;
        let base = format!("http://{addr}");
        let data = Data::load(&options, &base)?;
        // The Hugging Face CDN's port: another origin than `base`.
        let cdn_listener = TcpListener::bind(("127.0.0.1", 0))?;
        let cdn_addr = cdn_listener.local_addr()?;
        let hf_cdn_base = format!("http://{cdn_addr}");
        let state = Arc::new(State {
            data,
            faults: Mutex::new(HashMap::new()),
            counts: Mutex::new(HashMap::new()),
            bytes: Mutex::new(HashMap::new()),
            modes: Mutex::new(options.modes),
            base,
            gone: Mutex::new(Default::default()),
            admission: Admission::default(),
            hf_cdn_base,
        });
        let stop = Arc::new(AtomicBool::new(false));
        let cdn = accept(cdn_listener, state.clone(), stop.clone());
        let thread = accept(listener, state.clone(), stop.clone());
        Ok(StandIn {
            addr,
            state,
            stop,
            thread: Some(thread),
            cdn: (cdn_addr, Some(cdn)),
        })
    }

    /// `http://127.0.0.1:<port>`.
    pub fn base_url(&self) -> String {
        self.state.base.clone()
    }

    /// The address served.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The base URL of every service.
    pub fn urls(&self) -> ServiceUrls {
        service_urls(&self.state.base)
    }

    /// Answers the next `times` requests to `service` with `fault`.
    pub fn inject(&self, service: Service, fault: Fault, times: usize) {
        self.state.inject(service, fault, times);
    }

    /// Makes the CDN answer 404 for `id`'s photo from now on, as for an
    /// image deleted after its metadata was read (a permanent failure).
    pub fn remove_photo(&self, id: &str) {
        self.state.gone.lock().expect("gone").insert(id.to_owned());
    }

    /// Requests answered so far, per service (faults included).
    pub fn counts(&self) -> HashMap<Service, usize> {
        self.state.counts.lock().expect("counts").clone()
    }

    /// Body bytes sent so far, per service.
    pub fn bytes(&self) -> HashMap<Service, u64> {
        self.state.bytes.lock().expect("bytes").clone()
    }

    /// The most Overpass queries that were in flight at once, and how many
    /// were refused for want of a slot.
    pub fn overpass_counts(&self) -> (usize, usize) {
        self.state.admission.overpass_counts()
    }

    /// Changes how the services behave from the next request on.
    pub fn set_modes(&self, modes: Modes) {
        *self.state.modes.lock().expect("modes") = modes;
    }

    /// Blocks serving until the process is killed (for `mapit fixtures serve`).
    pub fn wait(mut self) {
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Serves `listener`'s connections, each on its own thread, until `stop`.
fn accept(listener: TcpListener, state: Arc<State>, stop: Arc<AtomicBool>) -> JoinHandle<()> {
    std::thread::spawn(move || {
        for conn in listener.incoming() {
            if stop.load(Ordering::SeqCst) {
                break;
            }
            if let Ok(stream) = conn {
                let st = state.clone();
                std::thread::spawn(move || serve_connection(stream, &st));
            }
        }
    })
}

impl Drop for StandIn {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        // Wake the accept loop so it sees the flag.
        let _ = TcpStream::connect_timeout(&self.addr, Duration::from_millis(200));
        let _ = TcpStream::connect_timeout(&self.cdn.0, Duration::from_millis(200));
        for t in [self.thread.take(), self.cdn.1.take()]
            .into_iter()
            .flatten()
        {
            let _ = t.join();
        }
    }
}
