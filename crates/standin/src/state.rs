//! What the connection threads share: the fixtures, the queued faults,
//! the counters and the current modes. Built by `standin` at start and
//! read by the connection loop and the routes.

use std::collections::{BTreeSet, HashMap};
use std::sync::Mutex;

use crate::admission::Admission;
use crate::fault::Fault;
use crate::fixtures::Data;
use crate::modes::Modes;
use crate::service::Service;

/// Shared by the connection threads.
pub(crate) struct State {
    pub(crate) data: Data,
    pub(crate) faults: Mutex<HashMap<Service, Vec<Fault>>>,
    pub(crate) counts: Mutex<HashMap<Service, usize>>,
    /// Body bytes sent, per service.
    pub(crate) bytes: Mutex<HashMap<Service, u64>>,
    pub(crate) modes: Mutex<Modes>,
    pub(crate) base: String,
    /// Image ids whose photo the CDN no longer has (404, for good).
    pub(crate) gone: Mutex<BTreeSet<String>>,
    /// Windows and slots the services refuse by.
    pub(crate) admission: Admission,
    /// The Hugging Face CDN's base URL (another port: another origin).
    pub(crate) hf_cdn_base: String,
}

impl State {
    /// Answers the next `times` requests to `service` with `fault`.
    pub(crate) fn inject(&self, service: Service, fault: Fault, times: usize) {
        self.faults
            .lock()
            .expect("faults")
            .entry(service)
            .or_default()
            .extend(std::iter::repeat_n(fault, times));
    }
}
