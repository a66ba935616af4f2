//! MAVLink 2 signing at the edge: the key from the parameters or the command line, the wall
//! clock read once per loop event, and the verdict on each incoming frame.
//!
//! Input: a [`SigningOptions`] (key, our link id, whether unsigned frames are refused); per
//! event the wall clock ([`wall_timestamp`], 10 µs units since 2015-01-01 UTC, the MAVLink
//! signing time base) and the raw bytes of each good frame the framer cut out.
//! Output: [`EdgeSigning::admit`] says whether a frame may go on (the verdict is counted in
//! [`SigningStats`]; a correctly signed frame also raises our signing time to its timestamp,
//! as the specification asks); the [`Signer`] that the [`Sender`](super::Sender) uses on
//! every outgoing frame; a [`SigningSummary`] for the run summaries.
//!
//! Contract: the computation (signature, timestamp rules, allowed-unsigned list) is
//! [`crate::signing`]'s; this module only wires it. A frame with a wrong signature, a replayed
//! or stale timestamp is always refused; an unsigned one only when signing is required and
//! its id is not in [`crate::signing::UNSIGNED_ALLOWED`].

use crate::config::CompanionParams;
use crate::signing::{
    timestamp_from_unix_us, Accepted, KeyError, Signer, SigningKey, SigningStats, Verifier,
};

/// How a loop signs and verifies.
#[derive(Debug, Clone)]
pub struct SigningOptions {
    pub key: SigningKey,
    /// Link id written into our signatures.
    pub link_id: u8,
    /// Refuse unsigned frames (except the allowed list).
    pub require: bool,
}

impl SigningOptions {
    /// From `companion.signing_key_file` (empty: `None`), `require_signing` and
    /// `signing_link_id`; a missing, unreadable or malformed key file is an error.
    pub fn from_params(p: &CompanionParams) -> Result<Option<Self>, KeyError> {
        let Some(path) = p.signing_key_file.get() else {
            return Ok(None);
        };
        Ok(Some(Self {
            key: SigningKey::from_file(path)?,
            link_id: p.signing_link_id,
            require: p.require_signing,
        }))
    }
}

/// What signing did in a run (absent from a summary when no key was given).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct SigningSummary {
    pub required: bool,
    /// Frames we signed and sent (or tried to send).
    pub frames_signed: u64,
    /// Frames we could not sign (48-bit timestamps exhausted), not sent.
    pub sign_errors: u64,
    /// The verifier's verdicts on incoming frames.
    #[serde(flatten)]
    pub verdicts: SigningStats,
}

impl SigningSummary {
    /// Every incoming frame refused by signing.
    pub fn refused(&self) -> u64 {
        let v = &self.verdicts;
        v.refused_unsigned + v.refused_malformed + v.bad_signature + v.replayed + v.stale_new_stream
    }

    /// One line for the human summaries.
    pub fn line(&self) -> String {
        let v = &self.verdicts;
        format!(
            "signing{}: signed out {} (errors {}) | in: signed ok {}, unsigned accepted {} (allowed list {}) | refused: unsigned {}, bad signature {}, replayed {}, stale new stream {}, malformed {}",
            if self.required { " (required)" } else { "" },
            self.frames_signed, self.sign_errors, v.signed_ok, v.unsigned_accepted,
            v.unsigned_listed, v.refused_unsigned, v.bad_signature, v.replayed,
            v.stale_new_stream, v.refused_malformed
        )
    }
}

/// The verifier of one loop (its signer lives in the loop's `Sender`).
#[derive(Debug, Clone)]
pub struct EdgeSigning {
    verifier: Verifier,
    required: bool,
}

impl EdgeSigning {
    /// The verifier, and the signer for the loop's `Sender`.
    pub fn new(o: SigningOptions) -> (Self, Signer) {
        let signer = Signer::new(o.key.clone(), o.link_id);
        let e = Self {
            verifier: Verifier::new(o.key, o.require),
            required: o.require,
        };
        (e, signer)
    }

    /// The verifier and the signer of an edge loop, or neither without a key.
    pub fn split(o: Option<SigningOptions>) -> (Option<Self>, Option<Signer>) {
        match o.map(Self::new) {
            Some((e, s)) => (Some(e), Some(s)),
            None => (None, None),
        }
    }

    /// Whether `frame` (raw bytes of one good frame) may go on; `now` from
    /// [`wall_timestamp`]. A correctly signed frame's timestamp raises `signer`'s time.
    pub fn admit(&mut self, frame: &[u8], now: u64, signer: Option<&mut Signer>) -> bool {
        match self.verifier.check(frame, now) {
            Ok(Accepted::Signed { timestamp, .. }) => {
                if let Some(s) = signer {
                    s.observe(timestamp);
                }
                true
            }
            Ok(Accepted::Unsigned { .. }) => true,
            Err(r) => {
                tracing::debug!("signing refused a frame: {r}");
                false
            }
        }
    }

    /// The summary, with the sender's counts.
    pub fn summary(&self, frames_signed: u64, sign_errors: u64) -> SigningSummary {
        SigningSummary {
            required: self.required,
            frames_signed,
            sign_errors,
            verdicts: self.verifier.stats,
        }
    }
}

/// The next frame of `parser` that `signing` admits (every frame without a key); a correctly
/// signed one raises the sender's signing time. `wall` from [`wall_timestamp`].
pub fn next_admitted(
    parser: &mut crate::frame::FrameParser,
    signing: &mut Option<EdgeSigning>,
    sender: &mut super::Sender,
    wall: u64,
) -> Option<crate::frame::Frame> {
    loop {
        let f = parser.next_frame()?;
        let admitted = match signing.as_mut() {
            Some(s) => s.admit(parser.last_frame(), wall, sender.signer_mut()),
            None => true,
        };
        if admitted {
            return Some(f);
        }
    }
}

/// The wall clock as a signing timestamp (10 µs units since 2015-01-01 UTC); 0 if the clock
/// is before 1970. Read at the edge only.
pub fn wall_timestamp() -> u64 {
    let us = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_micros().min(u64::MAX as u128) as u64)
        .unwrap_or(0);
    timestamp_from_unix_us(us)
}
