//! Where a simulated participant's reactions land in the simulated stream.
//!
//! The sleeves are synthesised on their own thread, a few strides ahead of what the consumer
//! (cue engine, Motion Test, decoder) is looking at. A command given "now" with
//! `SimControl::set` would take effect wherever the generator happens to be — a different
//! sample from run to run. The followers therefore schedule every command at an exact stream
//! sample (`SimControl::set_at`) that the generator cannot have passed yet: announced events
//! (a hold start shown by its cue, a motion shown by its prepare period) are scheduled as soon
//! as they are announced, and reactions to unannounced ones (the effort bar, "done") at least
//! [`STREAM_LEAD_S`] after the consumer saw them. With the same seed, a session gives the same
//! samples however the threads are scheduled.

/// How far ahead of the consumer the synthesis can run in the collection and Motion Test
/// runners is at most 7 strides of 40 ms (the generated and the prefetched chunk, the chunk in
/// hand, the acquisition's event in hand and its queue of 2): a command scheduled 0.3 s after the
/// stride the consumer sees always lands on its sample. It is also the shortest reaction to an
/// unannounced event (simple visual reaction times are 0.25–0.5 s, longer after spinal cord
/// injury).
pub const STREAM_LEAD_S: f64 = 0.3;

/// Session time to stream samples: `sample = (t − offset) × fs`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StreamTime {
    pub sample_rate_hz: f64,
    /// Session time of the stream's first sample (s): a resumed session starts at its offset.
    pub offset_s: f64,
}

impl StreamTime {
    /// The stream sample at session time `t_s` (the first sample when before the stream).
    pub fn sample(&self, t_s: f64) -> u64 {
        ((t_s - self.offset_s).max(0.0) * self.sample_rate_hz).round() as u64
    }

    /// The sample of a reaction `reaction_s` after `now_s`, no earlier than [`STREAM_LEAD_S`].
    pub fn reaction_sample(&self, now_s: f64, reaction_s: f64) -> u64 {
        self.sample(now_s + reaction_s.max(STREAM_LEAD_S))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn session_time_maps_to_samples_from_the_offset() {
        let t = StreamTime {
            sample_rate_hz: 4000.0,
            offset_s: 10.0,
        };
        assert_eq!(t.sample(10.0), 0);
        assert_eq!(t.sample(12.5), 10_000);
        assert_eq!(t.sample(3.0), 0);
        assert_eq!(t.reaction_sample(11.0, 0.1), 5_200);
        assert_eq!(t.reaction_sample(11.0, 0.5), 6_000);
    }
}
