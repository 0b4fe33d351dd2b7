//! LCM's log file format, the one `lcm-logger` writes and `lcm-logplayer` reads: a plain
//! sequence of events, each a 28-byte header followed by the channel name and the message.
//!
//! The header, every field big-endian:
//!
//! | bytes | field |
//! |---|---|
//! | 0-3 | sync word `0xEDA1DA01` ([`SYNC`]) |
//! | 4-11 | event number (`i64`): 0 for a file's first event, one more for each next one |
//! | 12-19 | timestamp (`i64`): when the message was received, microseconds since the Unix epoch |
//! | 20-23 | channel length (`i32`), in bytes: 1 to [`MAX_CHANNEL_LEN`] |
//! | 24-27 | data length (`i32`), in bytes, at least 0 |
//!
//! then the channel's bytes (no terminating NUL) and the message's bytes exactly as published
//! (the fingerprint first). There is no file header or trailer.
//!
//! The contract, as liblcm's own reader keeps it: a reader looks for the sync word byte by byte,
//! so bytes before an event are skipped ([`LogReader::skipped_bytes`] counts them, a cut sync
//! word at the end too); a channel length outside 1 to 999 ends the log as corrupt; a file that
//! ends inside an event after its sync word (a logger killed while writing) ends with
//! [`LogError::Truncated`] after every whole event before it.
//! [`LogWriter`] writes only events liblcm's reader accepts and numbers them from 0.

use std::fs::File;
use std::io::{self, BufReader, BufWriter, Read, Write};
use std::path::Path;

/// The word that starts every event.
pub const SYNC: u32 = 0xEDA1_DA01;
/// The longest channel name liblcm's reader accepts (bytes).
pub const MAX_CHANNEL_LEN: usize = 999;
/// The size of an event's header (bytes).
pub const HEADER_LEN: usize = 28;

/// One event of a log.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Event {
    /// Its number in the file (the writer's count; readers do not rely on it).
    pub number: i64,
    /// When it was received, microseconds since the Unix epoch.
    pub timestamp_us: i64,
    /// The channel (bytes that are no UTF-8 replaced).
    pub channel: String,
    /// The message as it was published.
    pub data: Vec<u8>,
}

/// What went wrong reading or writing a log.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    #[error(transparent)]
    Io(#[from] io::Error),
    #[error("channel name of {len} bytes: LCM logs take 1 to {MAX_CHANNEL_LEN}")]
    ChannelLength { len: usize },
    #[error("message of {len} bytes is too large for an LCM log")]
    DataLength { len: usize },
    #[error("the event at byte {offset} has channel length {len}: the log is corrupt there")]
    BadChannelLength { offset: u64, len: i32 },
    #[error("the event at byte {offset} has data length {len}: the log is corrupt there")]
    BadDataLength { offset: u64, len: i32 },
    #[error("the log ends inside the event at byte {offset}")]
    Truncated { offset: u64 },
}

/// Writes events to a log, numbering them from 0. Buffered: call [`LogWriter::flush`] (or
/// [`LogWriter::finish`]) before the file is read; dropping it flushes but loses any error.
#[derive(Debug)]
pub struct LogWriter<W: Write> {
    out: W,
    next: i64,
}

impl LogWriter<BufWriter<File>> {
    /// Creates (or truncates) the log file at `path`.
    pub fn create(path: &Path) -> io::Result<Self> {
        Ok(Self::new(BufWriter::new(File::create(path)?)))
    }

    /// Flushes the buffer and the file's data to the disk.
    pub fn finish(mut self) -> io::Result<()> {
        self.out.flush()?;
        self.out.get_ref().sync_data()
    }
}

impl<W: Write> LogWriter<W> {
    /// A log written to `out`, its first event numbered 0.
    pub fn new(out: W) -> Self {
        Self { out, next: 0 }
    }

    /// Appends one event; returns its number. A channel or message the format cannot hold is
    /// refused before anything is written.
    pub fn write(
        &mut self,
        timestamp_us: i64,
        channel: &str,
        data: &[u8],
    ) -> Result<i64, LogError> {
        let channel_len = channel.len();
        if !(1..=MAX_CHANNEL_LEN).contains(&channel_len) {
            return Err(LogError::ChannelLength { len: channel_len });
        }
        let data_len =
            i32::try_from(data.len()).map_err(|_| LogError::DataLength { len: data.len() })?;
        let mut header = [0u8; HEADER_LEN];
        header[0..4].copy_from_slice(&SYNC.to_be_bytes());
        header[4..12].copy_from_slice(&self.next.to_be_bytes());
        header[12..20].copy_from_slice(&timestamp_us.to_be_bytes());
        // At most MAX_CHANNEL_LEN: fits.
        header[20..24].copy_from_slice(&(channel_len as i32).to_be_bytes());
        header[24..28].copy_from_slice(&data_len.to_be_bytes());
        self.out.write_all(&header)?;
        self.out.write_all(channel.as_bytes())?;
        self.out.write_all(data)?;
        let number = self.next;
        self.next += 1;
        Ok(number)
    }

    /// How many events have been written.
    pub fn events(&self) -> u64 {
        self.next as u64
    }

    /// Writes out what is buffered.
    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }

    /// The underlying writer (not flushed).
    pub fn into_inner(self) -> W {
        self.out
    }
}

/// Reads the events of a log in order, as an iterator; it ends after the first error.
#[derive(Debug)]
pub struct LogReader<R: Read> {
    input: R,
    offset: u64,
    skipped: u64,
    done: bool,
}

impl LogReader<BufReader<File>> {
    /// Opens the log file at `path`.
    pub fn open(path: &Path) -> io::Result<Self> {
        Ok(Self::new(BufReader::new(File::open(path)?)))
    }
}

impl<R: Read> LogReader<R> {
    /// Reads a log from `input` (buffer it: the sync word is looked for byte by byte).
    pub fn new(input: R) -> Self {
        Self {
            input,
            offset: 0,
            skipped: 0,
            done: false,
        }
    }

    /// Bytes skipped so far because no event started there.
    pub fn skipped_bytes(&self) -> u64 {
        self.skipped
    }

    /// Reads up to `buf.len()` bytes; fewer only at the end of the input.
    fn fill(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let mut filled = 0;
        while filled < buf.len() {
            match self.input.read(&mut buf[filled..]) {
                Ok(0) => break,
                Ok(n) => filled += n,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
        self.offset += filled as u64;
        Ok(filled)
    }

    /// Advances to just after the next sync word; `false` at the end of the input.
    fn sync(&mut self) -> io::Result<bool> {
        let mut word = [0u8; 4];
        let n = self.fill(&mut word)?;
        if n < 4 {
            self.skipped += n as u64;
            return Ok(false);
        }
        while u32::from_be_bytes(word) != SYNC {
            let mut next = [0u8; 1];
            if self.fill(&mut next)? == 0 {
                self.skipped += 4;
                return Ok(false);
            }
            word.copy_within(1.., 0);
            word[3] = next[0];
            self.skipped += 1;
        }
        Ok(true)
    }

    fn next_event(&mut self) -> Result<Option<Event>, LogError> {
        if !self.sync()? {
            return Ok(None);
        }
        let start = self.offset - 4;
        let truncated = LogError::Truncated { offset: start };
        let mut rest = [0u8; HEADER_LEN - 4];
        if self.fill(&mut rest)? < rest.len() {
            return Err(truncated);
        }
        let number = i64::from_be_bytes(rest[0..8].try_into().expect("8 bytes"));
        let timestamp_us = i64::from_be_bytes(rest[8..16].try_into().expect("8 bytes"));
        let channel_len = i32::from_be_bytes(rest[16..20].try_into().expect("4 bytes"));
        let data_len = i32::from_be_bytes(rest[20..24].try_into().expect("4 bytes"));
        if channel_len <= 0 || channel_len as usize > MAX_CHANNEL_LEN {
            return Err(LogError::BadChannelLength {
                offset: start,
                len: channel_len,
            });
        }
        if data_len < 0 {
            return Err(LogError::BadDataLength {
                offset: start,
                len: data_len,
            });
        }
        let mut channel = vec![0u8; channel_len as usize];
        if self.fill(&mut channel)? < channel.len() {
            return Err(truncated);
        }
        // Read through `take` so that a corrupt length meets the end of the file, not a huge
        // allocation.
        let mut data = Vec::new();
        let n = (&mut self.input)
            .take(data_len as u64)
            .read_to_end(&mut data)?;
        self.offset += n as u64;
        if n < data_len as usize {
            return Err(truncated);
        }
        Ok(Some(Event {
            number,
            timestamp_us,
            channel: String::from_utf8_lossy(&channel).into_owned(),
            data,
        }))
    }
}

impl<R: Read> Iterator for LogReader<R> {
    type Item = Result<Event, LogError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        let item = self.next_event().transpose();
        if !matches!(item, Some(Ok(_))) {
            self.done = true;
        }
        item
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn written(events: &[(i64, &str, &[u8])]) -> Vec<u8> {
        let mut log = LogWriter::new(Vec::new());
        for (t, channel, data) in events {
            log.write(*t, channel, data).unwrap();
        }
        log.into_inner()
    }

    #[test]
    fn an_event_is_laid_out_as_lcm_specifies() {
        let bytes = written(&[
            (1, "A", b"x"),
            (0x0102_0304_0506_0708, "CH", b"\x00\xff\x10"),
        ]);
        let second = &bytes[HEADER_LEN + 2..];
        assert_eq!(
            second,
            [
                0xED, 0xA1, 0xDA, 0x01, // sync
                0, 0, 0, 0, 0, 0, 0, 1, // event number 1
                1, 2, 3, 4, 5, 6, 7, 8, // timestamp
                0, 0, 0, 2, // channel length
                0, 0, 0, 3, // data length
                b'C', b'H', 0x00, 0xff, 0x10,
            ]
        );
    }

    #[test]
    fn what_is_written_reads_back() {
        let events: [(i64, &str, &[u8]); 3] = [
            (10, "ROBOT_STATE", b"abc"),
            (11, "EMPTY", b""),
            (9, "X", &[0; 70_000]),
        ];
        let read: Vec<Event> = LogReader::new(&written(&events)[..])
            .collect::<Result<_, _>>()
            .unwrap();
        assert_eq!(read.len(), 3);
        for (k, (e, (t, channel, data))) in read.iter().zip(events).enumerate() {
            assert_eq!(e.number, k as i64);
            assert_eq!((e.timestamp_us, e.channel.as_str()), (t, channel));
            assert_eq!(e.data, data);
        }
    }

    #[test]
    fn bytes_before_an_event_are_skipped_and_counted() {
        let mut bytes = vec![0xED, 0xA1, 7, 7, 7];
        bytes.extend(written(&[(5, "A", b"1")]));
        let mut reader = LogReader::new(&bytes[..]);
        let event = reader.next().unwrap().unwrap();
        assert_eq!(
            (event.channel.as_str(), event.data.as_slice()),
            ("A", &b"1"[..])
        );
        assert!(reader.next().is_none());
        assert_eq!(reader.skipped_bytes(), 5);
    }

    #[test]
    fn a_cut_log_gives_its_whole_events_then_says_where_it_was_cut() {
        let bytes = written(&[(1, "A", b"one"), (2, "B", b"two")]);
        let first_len = HEADER_LEN + 1 + 3;
        for cut in [first_len + 6, first_len + HEADER_LEN, bytes.len() - 1] {
            let results: Vec<_> = LogReader::new(&bytes[..cut]).collect();
            assert_eq!(results.len(), 2, "cut at {cut}");
            assert_eq!(results[0].as_ref().unwrap().data, b"one");
            assert!(
                matches!(results[1], Err(LogError::Truncated { offset }) if offset == first_len as u64),
                "cut at {cut}: {:?}",
                results[1]
            );
        }
        // Cut inside the next sync word: that is no event yet, only bytes skipped.
        let mut reader = LogReader::new(&bytes[..first_len + 3]);
        assert_eq!(reader.by_ref().count(), 1);
        assert_eq!(reader.skipped_bytes(), 3);
        assert_eq!(LogReader::new(&[][..]).count(), 0);
    }

    #[test]
    fn corrupt_lengths_end_the_log() {
        let mut bytes = written(&[(1, "A", b"one")]);
        bytes[20..24].copy_from_slice(&1000i32.to_be_bytes());
        let results: Vec<_> = LogReader::new(&bytes[..]).collect();
        assert!(matches!(
            results[..],
            [Err(LogError::BadChannelLength {
                offset: 0,
                len: 1000
            })]
        ));
        let mut bytes = written(&[(1, "A", b"one")]);
        bytes[24..28].copy_from_slice(&(-1i32).to_be_bytes());
        let results: Vec<_> = LogReader::new(&bytes[..]).collect();
        assert!(matches!(
            results[..],
            [Err(LogError::BadDataLength { offset: 0, len: -1 })]
        ));
    }

    #[test]
    fn channels_the_format_cannot_hold_are_refused() {
        let mut log = LogWriter::new(Vec::new());
        assert!(matches!(
            log.write(0, "", b""),
            Err(LogError::ChannelLength { len: 0 })
        ));
        let long = "C".repeat(MAX_CHANNEL_LEN + 1);
        assert!(matches!(
            log.write(0, &long, b""),
            Err(LogError::ChannelLength { .. })
        ));
        assert_eq!(log.write(0, &long[1..], b"").unwrap(), 0);
        assert_eq!(log.events(), 1);
    }
}
