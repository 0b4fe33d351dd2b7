//! A small LCM transport over liblcm: open a provider URL, publish, subscribe with a closure,
//! dispatch with a time-out.
//!
//! Why not `lcm::Lcm` (lcm 0.2.0): it only has `Lcm::new()`, which reads the provider from the
//! process-global `LCM_DEFAULT_URL` (setting that is `unsafe` in edition 2024 and races with any
//! other thread reading the environment); it drops undecodable messages silently, panics on a
//! channel name containing NUL, and lets a panicking handler unwind through C. This module binds
//! the same liblcm functions the `lcm` crate binds, with `lcm_create(url)` taking the URL
//! explicitly; messages are encoded by [`crate::encode`] and decoded by [`crate::decode`].

use std::cell::RefCell;
use std::collections::VecDeque;
use std::ffi::{CStr, CString, c_char, c_int, c_uint, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind, resume_unwind};
use std::ptr::NonNull;
use std::rc::Rc;
use std::time::{Duration, Instant};

use crate::{ChannelFor, DecodeError, EncodeError, LcmType};

mod ffi {
    use std::ffi::{c_char, c_int, c_uint, c_void};

    #[repr(C)]
    pub struct LcmT {
        _opaque: [u8; 0],
    }

    #[repr(C)]
    pub struct SubscriptionT {
        _opaque: [u8; 0],
    }

    /// `lcm_recv_buf_t` of lcm.h (all fields declared for the layout; two are unused).
    #[repr(C)]
    #[allow(dead_code)]
    pub struct RecvBuf {
        pub data: *mut c_void,
        pub data_size: u32,
        pub recv_utime: i64,
        pub lcm: *mut LcmT,
    }

    pub type Handler = Option<
        unsafe extern "C" fn(rbuf: *const RecvBuf, channel: *const c_char, user: *mut c_void),
    >;

    #[link(name = "lcm")]
    unsafe extern "C" {
        pub fn lcm_create(provider: *const c_char) -> *mut LcmT;
        pub fn lcm_destroy(lcm: *mut LcmT);
        pub fn lcm_publish(
            lcm: *mut LcmT,
            channel: *const c_char,
            data: *const c_void,
            len: c_uint,
        ) -> c_int;
        pub fn lcm_subscribe(
            lcm: *mut LcmT,
            channel: *const c_char,
            handler: Handler,
            user: *mut c_void,
        ) -> *mut SubscriptionT;
        pub fn lcm_unsubscribe(lcm: *mut LcmT, sub: *mut SubscriptionT) -> c_int;
        pub fn lcm_subscription_set_queue_capacity(
            sub: *mut SubscriptionT,
            num_messages: c_int,
        ) -> c_int;
        pub fn lcm_handle_timeout(lcm: *mut LcmT, timeout_ms: c_int) -> c_int;
    }
}

/// How many heard and not yet dispatched messages a subscription that must lose none keeps
/// ([`Transport::set_queue_capacity`]): a recorder's, or a node's that takes every state
/// while it may be busy for a while (a planner solving). liblcm's own default is 30, three
/// control ticks of a run over all its channels; its receive buffer, about 1 MB, bounds the
/// queue further.
pub const DEEP_QUEUE: u32 = 10_000;

/// Failures of the transport.
#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    #[error(
        "liblcm could not open provider {url:?} (for udpm:// a multicast route is needed, \
         e.g. `ip route add 224.0.0.0/4 dev lo`; liblcm printed the cause on stderr)"
    )]
    Open { url: String },
    #[error("{what} {value:?} contains a NUL byte")]
    Nul { what: &'static str, value: String },
    #[error(transparent)]
    Encode(#[from] EncodeError),
    #[error("message of {len} bytes is too large for LCM")]
    TooLarge { len: usize },
    #[error("liblcm failed to publish on {channel:?}")]
    Publish { channel: String },
    #[error("liblcm failed to subscribe to {channel:?}")]
    Subscribe { channel: String },
    #[error("unknown subscription {0:?}")]
    UnknownSubscription(SubscriptionId),
    #[error("liblcm failed to unsubscribe from {channel:?}")]
    Unsubscribe { channel: String },
    #[error("liblcm failed while waiting for messages")]
    Handle,
    #[error("undecodable message on {channel:?}: {source}")]
    Decode {
        channel: String,
        #[source]
        source: DecodeError,
    },
}

/// Identifies one subscription of a [`Transport`] (for [`Transport::unsubscribe`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct SubscriptionId(u64);

/// What handlers leave behind during one dispatch, reported when `lcm_handle_timeout` returns.
#[derive(Default)]
struct Pending {
    errors: VecDeque<TransportError>,
    panic: Option<Box<dyn std::any::Any + Send>>,
}

/// One message as liblcm hands it to a subscription, before any decoding.
#[derive(Debug, Clone, Copy)]
pub struct Received<'a> {
    /// The channel it arrived on (not UTF-8: the invalid bytes replaced).
    pub channel: &'a str,
    /// The message's bytes, fingerprint first.
    pub data: &'a [u8],
    /// When liblcm received it, microseconds since the Unix epoch (what `lcm-logger` records).
    pub recv_utime: i64,
}

type ErasedHandler = dyn FnMut(Received<'_>);

struct Subscription {
    id: SubscriptionId,
    channel: String,
    raw: NonNull<ffi::SubscriptionT>,
    /// The address handed to liblcm as `user_data`; boxed twice so it is thin and stable.
    _handler: Box<Box<ErasedHandler>>,
}

/// One liblcm instance. Not `Send`: handlers are plain `FnMut` closures that run on the thread
/// that calls [`Transport::handle_timeout`] (as with `lcm::Lcm`).
pub struct Transport {
    raw: NonNull<ffi::LcmT>,
    url: String,
    subscriptions: Vec<Subscription>,
    next_id: u64,
    pending: Rc<RefCell<Pending>>,
}

impl std::fmt::Debug for Transport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Transport")
            .field("url", &self.url)
            .field(
                "subscriptions",
                &self
                    .subscriptions
                    .iter()
                    .map(|s| &s.channel)
                    .collect::<Vec<_>>(),
            )
            .finish()
    }
}

/// Called by liblcm for each message of a subscription, from inside `lcm_handle_timeout`.
unsafe extern "C" fn dispatch(
    rbuf: *const ffi::RecvBuf,
    channel: *const c_char,
    user: *mut c_void,
) {
    // SAFETY: `user` is the `Box<ErasedHandler>` address registered in `subscribe`, which lives
    // until after `lcm_unsubscribe`/`lcm_destroy`; liblcm calls this only from
    // `lcm_handle_timeout`, which holds `&mut Transport`, so nothing else touches the handler.
    let handler = unsafe { &mut *user.cast::<Box<ErasedHandler>>() };
    // SAFETY: liblcm passes a valid receive buffer for the duration of the call.
    let rbuf = unsafe { &*rbuf };
    let bytes: &[u8] = if rbuf.data.is_null() || rbuf.data_size == 0 {
        &[]
    } else {
        // SAFETY: `data` points to `data_size` received bytes, valid during the call.
        unsafe { std::slice::from_raw_parts(rbuf.data.cast::<u8>(), rbuf.data_size as usize) }
    };
    let channel = if channel.is_null() {
        std::borrow::Cow::Borrowed("")
    } else {
        // SAFETY: liblcm passes the NUL-terminated channel name, valid during the call.
        unsafe { CStr::from_ptr(channel) }.to_string_lossy()
    };
    handler(Received {
        channel: &channel,
        data: bytes,
        recv_utime: rbuf.recv_utime,
    });
}

impl Transport {
    /// Opens liblcm on an explicit provider URL, e.g. `memq://`, `udpm://239.255.76.67:7667?ttl=0`
    /// or `file:///path/log?mode=w`.
    pub fn open(url: &str) -> Result<Transport, TransportError> {
        let c_url = CString::new(url).map_err(|_| TransportError::Nul {
            what: "provider URL",
            value: url.to_owned(),
        })?;
        // SAFETY: `c_url` is a valid NUL-terminated string for the duration of the call.
        let raw = unsafe { ffi::lcm_create(c_url.as_ptr()) };
        Self::wrap(raw, url.to_owned())
    }

    /// Opens liblcm on the provider of `LCM_DEFAULT_URL` (liblcm's default when unset), the
    /// convention every LCM tool honours; for nodes whose launcher sets it.
    pub fn open_default() -> Result<Transport, TransportError> {
        let url = std::env::var("LCM_DEFAULT_URL").unwrap_or_else(|_| "(liblcm default)".into());
        // SAFETY: a null provider asks liblcm to read LCM_DEFAULT_URL itself.
        let raw = unsafe { ffi::lcm_create(std::ptr::null()) };
        Self::wrap(raw, url)
    }

    fn wrap(raw: *mut ffi::LcmT, url: String) -> Result<Transport, TransportError> {
        let raw = NonNull::new(raw).ok_or_else(|| TransportError::Open { url: url.clone() })?;
        Ok(Transport {
            raw,
            url,
            subscriptions: Vec::new(),
            next_id: 0,
            pending: Rc::default(),
        })
    }

    /// The provider URL this transport was opened on.
    pub fn url(&self) -> &str {
        &self.url
    }

    /// Encodes `msg` (fingerprint first) and publishes it.
    pub fn publish<M: LcmType>(
        &self,
        channel: impl ChannelFor<M>,
        msg: &M,
    ) -> Result<(), TransportError> {
        self.publish_bytes(channel.name(), &crate::encode(msg)?)
    }

    /// Publishes `bytes` as they are on `name`: for tools that relay recorded messages, and for
    /// tests of what a node does with bytes that are no message of the channel's type.
    pub fn publish_bytes(&self, name: &str, bytes: &[u8]) -> Result<(), TransportError> {
        let c_channel = channel_cstring(name)?;
        let len = c_uint::try_from(bytes.len())
            .map_err(|_| TransportError::TooLarge { len: bytes.len() })?;
        // SAFETY: all pointers are valid for the call; liblcm copies the data before returning.
        let rc = unsafe {
            ffi::lcm_publish(
                self.raw.as_ptr(),
                c_channel.as_ptr(),
                bytes.as_ptr().cast(),
                len,
            )
        };
        if rc == 0 {
            Ok(())
        } else {
            Err(TransportError::Publish {
                channel: name.to_owned(),
            })
        }
    }

    /// Calls `handler` with every message of type `M` that arrives on `channel` while
    /// [`Transport::handle_timeout`] runs. liblcm treats the channel as a regular expression
    /// matched against the whole channel name (plain names match only themselves). A message that
    /// does not decode as `M` is reported as [`TransportError::Decode`] by the handle call.
    pub fn subscribe<M, F>(
        &mut self,
        channel: impl ChannelFor<M>,
        mut handler: F,
    ) -> Result<SubscriptionId, TransportError>
    where
        M: LcmType,
        F: FnMut(M) + 'static,
    {
        let name = channel.name().to_owned();
        let pending = Rc::clone(&self.pending);
        let erased: Box<ErasedHandler> = Box::new(move |received: Received<'_>| {
            match crate::decode::<M>(received.data) {
                Ok(msg) => {
                    // Unwinding through liblcm would abort; the panic is resumed after dispatch.
                    if let Err(payload) = catch_unwind(AssertUnwindSafe(|| handler(msg))) {
                        pending.borrow_mut().panic.get_or_insert(payload);
                    }
                }
                Err(source) => pending
                    .borrow_mut()
                    .errors
                    .push_back(TransportError::Decode {
                        channel: received.channel.to_owned(),
                        source,
                    }),
            }
        });
        self.register(name, erased)
    }

    /// Calls `handler` with every message on a channel that `pattern` matches, undecoded, while
    /// [`Transport::handle_timeout`] runs: for tools that record, relay or inspect any channel.
    /// liblcm matches `pattern` as a regular expression against the whole channel name, so
    /// `".*"` hears every channel. A panic in the handler is resumed by the handle call.
    pub fn subscribe_raw<F>(
        &mut self,
        pattern: &str,
        mut handler: F,
    ) -> Result<SubscriptionId, TransportError>
    where
        F: FnMut(Received<'_>) + 'static,
    {
        let pending = Rc::clone(&self.pending);
        let erased: Box<ErasedHandler> = Box::new(move |received: Received<'_>| {
            if let Err(payload) = catch_unwind(AssertUnwindSafe(|| handler(received))) {
                pending.borrow_mut().panic.get_or_insert(payload);
            }
        });
        self.register(pattern.to_owned(), erased)
    }

    /// Hands `handler` to liblcm as the subscription to `name` and keeps it alive with it.
    fn register(
        &mut self,
        name: String,
        handler: Box<ErasedHandler>,
    ) -> Result<SubscriptionId, TransportError> {
        let c_channel = channel_cstring(&name)?;
        let mut handler_box = Box::new(handler);
        let user: *mut Box<ErasedHandler> = &mut *handler_box;
        // SAFETY: the pointers are valid; `user` stays valid until the subscription is removed
        // (the box is stored in `self.subscriptions` and dropped only after unsubscribing).
        let raw = unsafe {
            ffi::lcm_subscribe(
                self.raw.as_ptr(),
                c_channel.as_ptr(),
                Some(dispatch),
                user.cast(),
            )
        };
        let raw = NonNull::new(raw).ok_or_else(|| TransportError::Subscribe {
            channel: name.clone(),
        })?;
        let id = SubscriptionId(self.next_id);
        self.next_id += 1;
        self.subscriptions.push(Subscription {
            id,
            channel: name,
            raw,
            _handler: handler_box,
        });
        Ok(id)
    }

    /// Lets liblcm keep up to `messages` received and not yet dispatched messages for the
    /// subscription `id` (liblcm's default is 30, counted over every channel the subscription
    /// matches); what arrives while the queue is full is dropped by liblcm before any handler
    /// sees it. A subscription to many channels that is handled only now and then, as a
    /// recorder's, needs more. `messages` is at least 1 (liblcm's "no limit" is not offered).
    pub fn set_queue_capacity(
        &mut self,
        id: SubscriptionId,
        messages: u32,
    ) -> Result<(), TransportError> {
        let sub = self
            .subscriptions
            .iter()
            .find(|s| s.id == id)
            .ok_or(TransportError::UnknownSubscription(id))?;
        let capacity = c_int::try_from(messages.max(1)).unwrap_or(c_int::MAX);
        // SAFETY: `sub.raw` was returned by `lcm_subscribe` on this instance and not yet removed.
        unsafe { ffi::lcm_subscription_set_queue_capacity(sub.raw.as_ptr(), capacity) };
        Ok(())
    }

    /// Removes a subscription; its handler is dropped.
    pub fn unsubscribe(&mut self, id: SubscriptionId) -> Result<(), TransportError> {
        let index = self
            .subscriptions
            .iter()
            .position(|s| s.id == id)
            .ok_or(TransportError::UnknownSubscription(id))?;
        let sub = self.subscriptions.remove(index);
        // SAFETY: `sub.raw` was returned by `lcm_subscribe` on this instance and not yet removed.
        let rc = unsafe { ffi::lcm_unsubscribe(self.raw.as_ptr(), sub.raw.as_ptr()) };
        if rc == 0 {
            Ok(())
        } else {
            // liblcm may still hold the handler address: keep the box alive with the instance.
            let channel = sub.channel.clone();
            self.subscriptions.push(sub);
            Err(TransportError::Unsubscribe { channel })
        }
    }

    /// Waits up to `timeout` (rounded up to whole milliseconds) for messages and dispatches those
    /// that arrived. Returns `Ok(true)` if something was dispatched, `Ok(false)` on time-out or
    /// when a signal (Ctrl-C) cut the wait short, so the caller can look at what it flagged.
    /// An error a handler ran into (an undecodable message) is returned by this call; a panic in
    /// a handler is resumed here.
    pub fn handle_timeout(&mut self, timeout: Duration) -> Result<bool, TransportError> {
        let ms = c_int::try_from(timeout.as_micros().div_ceil(1000)).unwrap_or(c_int::MAX);
        // SAFETY: the instance is valid; handlers only touch their own state and `pending`.
        let rc = unsafe { ffi::lcm_handle_timeout(self.raw.as_ptr(), ms) };
        // liblcm returns -1 with errno EINTR when a signal interrupts its select().
        let interrupted =
            rc < 0 && std::io::Error::last_os_error().kind() == std::io::ErrorKind::Interrupted;
        let panic = self.pending.borrow_mut().panic.take();
        if let Some(payload) = panic {
            resume_unwind(payload);
        }
        let error = self.pending.borrow_mut().errors.pop_front();
        if let Some(e) = error {
            return Err(e);
        }
        match rc {
            _ if interrupted => Ok(false),
            rc if rc < 0 => Err(TransportError::Handle),
            0 => Ok(false),
            _ => Ok(true),
        }
    }

    /// Dispatches messages until `done()` holds or `timeout` has passed; returns whether `done()`
    /// held. `done` is checked before the first wait, so an already satisfied condition returns
    /// at once.
    pub fn handle_until(
        &mut self,
        timeout: Duration,
        mut done: impl FnMut() -> bool,
    ) -> Result<bool, TransportError> {
        let deadline = Instant::now() + timeout;
        loop {
            if done() {
                return Ok(true);
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(false);
            }
            self.handle_timeout(deadline - now)?;
        }
    }
}

impl Drop for Transport {
    fn drop(&mut self) {
        // SAFETY: the instance is valid and destroyed once; liblcm releases the subscriptions, and
        // the handler boxes (dropped after this body) are no longer referenced.
        unsafe { ffi::lcm_destroy(self.raw.as_ptr()) };
    }
}

fn channel_cstring(name: &str) -> Result<CString, TransportError> {
    CString::new(name).map_err(|_| TransportError::Nul {
        what: "channel name",
        value: name.to_owned(),
    })
}
