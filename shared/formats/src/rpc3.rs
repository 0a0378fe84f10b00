//! RPC-III time-history files (`.rsp`, `.drv`, `.tim`), read and written as `docs/rpc3.md` describes.
//!
//! Layout: 512-byte blocks. The header is `NUM_HEADER_BLOCKS` blocks of four 128-byte records,
//! each a 32-byte key and a 96-byte value, ASCII and NUL-padded; the first three records are
//! `FORMAT`, `NUM_HEADER_BLOCKS` and `NUM_PARAMS`. The data starts at `NUM_HEADER_BLOCKS * 512`:
//! for each group, for each channel, `PTS_PER_GROUP` samples. Integer data is scaled by
//! `SCALE.CHAN_n`; 32-bit float data is stored as physical values.
//!
//! The reader never trusts a header number before checking it against the file size, uses
//! checked arithmetic throughout and returns a [`FormatError`] rather than panicking.

use std::collections::HashMap;
use std::path::Path;

use crate::timehistory::{write_atomic, ChannelInfo, FormatError, TimeHistory, TimeType};

/// Bytes in one RPC-III block.
pub const BLOCK_BYTES: usize = 512;
/// Bytes in one header record (key + value).
pub const RECORD_BYTES: usize = 128;
/// Bytes of a header record's key.
pub const KEY_BYTES: usize = 32;
/// Bytes of a header record's value.
pub const VALUE_BYTES: usize = 96;
/// `INT_FULL_SCALE` when a file does not give one, and the one rigloop writes.
pub const DEFAULT_INT_FULL_SCALE: i32 = 32752;
/// `PTS_PER_FRAME` rigloop writes for files of at least this many samples.
pub const DEFAULT_PTS_PER_FRAME: usize = 1024;

/// Largest `PTS_PER_GROUP` the writer accepts, so a bad option cannot demand a huge buffer.
pub const MAX_PTS_PER_GROUP: usize = 1 << 24;

/// How samples are stored in the data section (`DATA_TYPE`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DataType {
    /// 16-bit integers scaled per channel by `SCALE.CHAN_n` (`SHORT_INTEGER`), the format's
    /// default and the most widely readable.
    #[default]
    ShortInteger,
    /// 32-bit IEEE floats holding physical values (`FLOATING_POINT`).
    FloatingPoint,
}

/// Byte order of the data section (`FORMAT`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Endian {
    /// `BINARY_IEEE_LITTLE_END`, what rigloop writes by default.
    #[default]
    Little,
    /// `BINARY_IEEE_BIG_END`; written only for tests and fixtures.
    Big,
}

/// Options for [`write_rpc3`] and [`encode_rpc3`].
///
/// The defaults (`Rpc3WriteOptions::default()`) write little-endian `SHORT_INTEGER` data with
/// 1024 points per frame (a smaller power of two for short histories) and one frame per group.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rpc3WriteOptions {
    /// Sample storage.
    pub data_type: DataType,
    /// Byte order.
    pub endian: Endian,
    /// `PTS_PER_FRAME`; must be a power of two. `None` chooses 1024, or the smallest power of two
    /// that holds the whole history when it is shorter.
    pub pts_per_frame: Option<usize>,
    /// Frames per group (`PTS_PER_GROUP = frames_per_group * PTS_PER_FRAME`). `None` chooses 1:
    /// one frame per group is what every reader handles, including those that ignore groups.
    pub frames_per_group: Option<usize>,
    /// `INT_FULL_SCALE`: the integer that each channel's largest magnitude maps to (1..=32767).
    pub int_full_scale: i32,
    /// Extra header records `(KEY, VALUE)` written after the standard ones (for example
    /// `RIGLOOP_STATUS`): ASCII, a key shorter than 32 bytes and a value shorter than 96. A key
    /// the writer sets itself (`FORMAT`, `DELTA_T`, `DESC.CHAN_1`, ...) is refused. Readers ignore
    /// keys they do not know, so other RPC-III tools read such a file as usual.
    pub extra_headers: Vec<(String, String)>,
}

impl Default for Rpc3WriteOptions {
    fn default() -> Self {
        Rpc3WriteOptions {
            data_type: DataType::ShortInteger,
            endian: Endian::Little,
            pts_per_frame: None,
            frames_per_group: None,
            int_full_scale: DEFAULT_INT_FULL_SCALE,
            extra_headers: Vec::new(),
        }
    }
}

/// Reads an RPC-III time-history file.
///
/// Errors name the file and the offending header key, byte offset or data size.
pub fn read_rpc3(path: &Path) -> Result<TimeHistory, FormatError> {
    let name = path.display().to_string();
    let bytes = crate::timehistory::read_input(path)?;
    parse_rpc3(&bytes, &name)
}

/// The header records of an RPC-III file at `path`, `(KEY, VALUE)` in file order, keys and
/// values trimmed (for keys [`read_rpc3`] does not use, such as `RIGLOOP_STATUS`).
pub fn read_rpc3_header(path: &Path) -> Result<Vec<(String, String)>, FormatError> {
    let name = path.display().to_string();
    let bytes = crate::timehistory::read_input(path)?;
    parse_rpc3_header(&bytes, &name)
}

/// The header records of the bytes of an RPC-III file, `(KEY, VALUE)` in file order; `name`
/// names the file in errors. Only the header is read: the file must hold the `NUM_PARAMS`
/// records it announces.
pub fn parse_rpc3_header(bytes: &[u8], name: &str) -> Result<Vec<(String, String)>, FormatError> {
    let short = || FormatError::Header {
        file: name.to_string(),
        offset: bytes.len() as u64,
        message: "the file ends inside the header".to_string(),
    };
    let np_rec = parse_record(bytes, 2).ok_or_else(short)?;
    if !np_rec.key.eq_ignore_ascii_case("NUM_PARAMS") {
        return Err(FormatError::Header {
            file: name.to_string(),
            offset: np_rec.offset,
            message: format!("header record 3 has key {:?} where an RPC-III file has NUM_PARAMS", np_rec.key),
        });
    }
    let np = parse_uint(&np_rec.value).ok_or_else(|| bad_value(name, &np_rec, "not a non-negative integer"))?;
    if np > (bytes.len() / RECORD_BYTES) as u64 {
        return Err(short());
    }
    (0..np as usize).map(|i| parse_record(bytes, i).map(|r| (r.key, r.value)).ok_or_else(short)).collect()
}

/// One header record: trimmed key and value and the byte offset of the record.
struct Record {
    key: String,
    value: String,
    offset: u64,
}

/// The parsed header: records plus an index from upper-cased key to the first record with it.
struct Header<'a> {
    file: &'a str,
    records: Vec<Record>,
    index: HashMap<String, usize>,
}

fn field_text(bytes: &[u8]) -> String {
    let end = bytes.iter().position(|&b| b == 0).unwrap_or(bytes.len());
    String::from_utf8_lossy(&bytes[..end]).trim().to_string()
}

fn parse_record(bytes: &[u8], index: usize) -> Option<Record> {
    let start = index.checked_mul(RECORD_BYTES)?;
    let rec = bytes.get(start..start.checked_add(RECORD_BYTES)?)?;
    Some(Record { key: field_text(&rec[..KEY_BYTES]), value: field_text(&rec[KEY_BYTES..]), offset: start as u64 })
}

/// Shows a header value in an error: numbers as they are, text quoted.
fn shown(value: &str) -> String {
    if !value.is_empty() && value.parse::<f64>().is_ok() {
        value.to_string()
    } else {
        format!("{value:?}")
    }
}

fn bad_value(file: &str, rec: &Record, problem: impl Into<String>) -> FormatError {
    FormatError::HeaderValue {
        file: file.to_string(),
        key: rec.key.clone(),
        offset: rec.offset,
        value: shown(&rec.value),
        problem: problem.into(),
    }
}

fn parse_uint(text: &str) -> Option<u64> {
    let t = text.trim();
    if let Ok(v) = t.parse::<u64>() {
        return Some(v);
    }
    // Some writers print integers as floats ("1024.0").
    let f = parse_float(t)?;
    if f >= 0.0 && f.fract() == 0.0 && f < 9.0e15 {
        Some(f as u64)
    } else {
        None
    }
}

fn parse_float(text: &str) -> Option<f64> {
    let t = text.trim();
    let v = match t.parse::<f64>() {
        Ok(v) => v,
        // Fortran-style exponent ("1.0D-03").
        Err(_) => t.replace(['D', 'd'], "E").parse::<f64>().ok()?,
    };
    v.is_finite().then_some(v)
}

impl<'a> Header<'a> {
    fn get(&self, key: &str) -> Option<&Record> {
        self.index.get(&key.to_ascii_uppercase()).and_then(|&i| self.records.get(i))
    }

    fn require(&self, key: &str) -> Result<&Record, FormatError> {
        self.get(key).ok_or_else(|| FormatError::MissingKey { file: self.file.to_string(), key: key.to_string() })
    }

    fn uint(&self, rec: &Record) -> Result<u64, FormatError> {
        parse_uint(&rec.value).ok_or_else(|| bad_value(self.file, rec, "not a non-negative integer"))
    }

    fn req_uint(&self, key: &str) -> Result<(u64, &Record), FormatError> {
        let rec = self.require(key)?;
        Ok((self.uint(rec)?, rec))
    }

    fn float(&self, rec: &Record) -> Result<f64, FormatError> {
        parse_float(&rec.value).ok_or_else(|| bad_value(self.file, rec, "not a finite number"))
    }
}

/// Parses the bytes of an RPC-III time-history file; `name` names the file in errors.
pub fn parse_rpc3(bytes: &[u8], name: &str) -> Result<TimeHistory, FormatError> {
    let file = name;
    let len = bytes.len() as u64;
    if bytes.len() < BLOCK_BYTES {
        return Err(FormatError::Header {
            file: file.to_string(),
            offset: len,
            message: format!("the file is {len} bytes, shorter than one {BLOCK_BYTES}-byte header block"),
        });
    }
    // The first three records, in this order.
    let mut first = Vec::with_capacity(3);
    for (i, want) in ["FORMAT", "NUM_HEADER_BLOCKS", "NUM_PARAMS"].into_iter().enumerate() {
        let rec = parse_record(bytes, i).ok_or_else(|| FormatError::Header {
            file: file.to_string(),
            offset: len,
            message: "the file ends inside the first header block".to_string(),
        })?;
        if !rec.key.eq_ignore_ascii_case(want) {
            return Err(FormatError::Header {
                file: file.to_string(),
                offset: rec.offset,
                message: format!("header record {} has key {:?} where an RPC-III file has {want}", i + 1, rec.key),
            });
        }
        first.push(rec);
    }
    let format_rec = &first[0];
    let big_endian = match format_rec.value.to_ascii_uppercase().as_str() {
        "BINARY_IEEE_LITTLE_END" | "BINARY" => false,
        "BINARY_IEEE_BIG_END" => true,
        _ => return Err(bad_value(file, format_rec, "not BINARY_IEEE_LITTLE_END, BINARY_IEEE_BIG_END or BINARY")),
    };
    let nhb_rec = &first[1];
    let nhb = parse_uint(&nhb_rec.value).ok_or_else(|| bad_value(file, nhb_rec, "not a non-negative integer"))?;
    if nhb == 0 {
        return Err(bad_value(file, nhb_rec, "but a file has at least one header block"));
    }
    let header_len = nhb.checked_mul(BLOCK_BYTES as u64).filter(|&h| h <= len).ok_or_else(|| {
        bad_value(file, nhb_rec, format!("but the file is only {len} bytes, shorter than that many 512-byte blocks"))
    })?;
    let np_rec = &first[2];
    let np = parse_uint(&np_rec.value).ok_or_else(|| bad_value(file, np_rec, "not a non-negative integer"))?;
    let capacity = nhb * 4; // cannot overflow: nhb <= len / 512
    if np < 3 || np > capacity {
        return Err(bad_value(file, np_rec, format!("but {nhb} header blocks hold between 3 and {capacity} records")));
    }
    // np <= len / 128, so this allocation is bounded by the file size.
    let mut records = Vec::with_capacity(np as usize);
    let mut index = HashMap::new();
    for i in 0..np as usize {
        let rec = parse_record(bytes, i).ok_or_else(|| FormatError::Header {
            file: file.to_string(),
            offset: len,
            message: "the file ends inside the header".to_string(),
        })?;
        index.entry(rec.key.to_ascii_uppercase()).or_insert(i);
        records.push(rec);
    }
    let h = Header { file, records, index };

    let ft = h.require("FILE_TYPE")?;
    if !ft.value.eq_ignore_ascii_case("TIME_HISTORY") {
        return Err(bad_value(file, ft, "not TIME_HISTORY, the only RPC-III file type rigloop reads"));
    }
    let time_type = match h.get("TIME_TYPE") {
        None => TimeType::Response,
        Some(rec) => TimeType::from_rpc3(&rec.value)
            .ok_or_else(|| bad_value(file, rec, "not DRIVE, RESPONSE, MULT_DRIVE or MULT_RESP"))?,
    };
    let dt_rec = h.require("DELTA_T")?;
    let dt = h.float(dt_rec)?;
    if dt <= 0.0 {
        return Err(bad_value(file, dt_rec, "not a positive sample interval"));
    }
    let (channels, ch_rec) = h.req_uint("CHANNELS")?;
    if channels == 0 {
        return Err(bad_value(file, ch_rec, "but a time history has at least one channel"));
    }
    if channels > len {
        return Err(bad_value(file, ch_rec, format!("more channels than a file of {len} bytes can describe")));
    }
    let (ppf, ppf_rec) = h.req_uint("PTS_PER_FRAME")?;
    if !ppf.is_power_of_two() {
        return Err(bad_value(file, ppf_rec, "not a power of two"));
    }
    let (ppg, ppg_rec) = h.req_uint("PTS_PER_GROUP")?;
    if ppg == 0 || ppg % ppf != 0 {
        return Err(bad_value(file, ppg_rec, format!("not a positive multiple of PTS_PER_FRAME ({ppf})")));
    }
    let (frames, frames_rec) = h.req_uint("FRAMES")?;
    let data_type = match h.get("DATA_TYPE") {
        None => DataType::ShortInteger,
        Some(rec) => match rec.value.to_ascii_uppercase().as_str() {
            "SHORT_INTEGER" => DataType::ShortInteger,
            "FLOATING_POINT" => DataType::FloatingPoint,
            _ => return Err(bad_value(file, rec, "not SHORT_INTEGER or FLOATING_POINT")),
        },
    };
    if let Some(rec) = h.get("INT_FULL_SCALE") {
        let v = h.uint(rec)?;
        if v == 0 || v > 32767 {
            return Err(bad_value(file, rec, "not between 1 and 32767"));
        }
    }
    if let Some(rec) = h.get("HALF_FRAMES") {
        let v = rec.value.to_ascii_uppercase();
        if !matches!(v.as_str(), "0" | "1" | "YES" | "NO") {
            return Err(bad_value(file, rec, "not 0, 1, YES or NO"));
        }
    }

    // Sizes: every product checked, everything compared with the file before any allocation.
    let too_big = || {
        bad_value(
            file,
            frames_rec,
            format!("implying more data than a file can hold with {channels} channels and PTS_PER_FRAME {ppf}"),
        )
    };
    let points = frames.checked_mul(ppf).ok_or_else(too_big)?;
    let samples = match h.get("SAMPLES") {
        None => points,
        Some(rec) => {
            let s = h.uint(rec)?;
            if s > points {
                return Err(bad_value(file, rec, format!("more than FRAMES * PTS_PER_FRAME = {points}")));
            }
            s
        }
    };
    let bps: u64 = match data_type {
        DataType::ShortInteger => 2,
        DataType::FloatingPoint => 4,
    };
    let frames_per_group = ppg / ppf;
    let full_groups = frames / frames_per_group;
    let rem_frames = frames % frames_per_group;
    let groups = full_groups + u64::from(rem_frames > 0);
    let per_point = channels.checked_mul(bps).ok_or_else(too_big)?;
    let padded = groups.checked_mul(ppg).and_then(|p| p.checked_mul(per_point)).ok_or_else(too_big)?;
    let unpadded = full_groups
        .checked_mul(ppg)
        .and_then(|p| p.checked_add(rem_frames * ppf)) // rem_frames * ppf < ppg
        .and_then(|p| p.checked_mul(per_point))
        .ok_or_else(too_big)?;
    let actual = len - header_len;
    let last_group_points = if actual == padded {
        ppg
    } else if actual == unpadded {
        rem_frames * ppf
    } else {
        let expected = if padded == unpadded {
            format!("{padded} bytes")
        } else {
            format!("{padded} bytes (last group padded) or {unpadded} bytes (last group unpadded)")
        };
        return Err(FormatError::DataSize { file: file.to_string(), offset: header_len, actual, expected });
    };

    // From here on every count is bounded by the file size.
    let to_usize = |v: u64| usize::try_from(v).map_err(|_| too_big());
    let nc = to_usize(channels)?;
    let n = to_usize(samples)?;
    let ppg_u = to_usize(ppg)?;
    let groups_u = to_usize(groups)?;
    let last_u = to_usize(last_group_points)?;
    let bps_u = bps as usize;

    let mut infos = Vec::with_capacity(nc);
    let mut scales = Vec::with_capacity(nc);
    for c in 1..=nc {
        let name = h
            .get(&format!("DESC.CHAN_{c}"))
            .map(|r| r.value.clone())
            .filter(|v| !v.is_empty())
            .unwrap_or_else(|| format!("chan_{c}"));
        let unit = h.get(&format!("UNITS.CHAN_{c}")).map(|r| r.value.clone()).unwrap_or_default();
        let scale = match h.get(&format!("SCALE.CHAN_{c}")) {
            Some(rec) => h.float(rec)?,
            None => 1.0,
        };
        infos.push(ChannelInfo { name, unit });
        scales.push(scale);
    }

    let data_bytes = bytes.get(header_len as usize..).unwrap_or(&[]);
    let mut data: Vec<Vec<f64>> = (0..nc).map(|_| Vec::with_capacity(n)).collect();
    let truncated =
        || FormatError::DataSize { file: file.to_string(), offset: header_len, actual, expected: "more".to_string() };
    let mut pos = 0usize;
    for g in 0..groups_u {
        let glen = if g + 1 == groups_u { last_u } else { ppg_u };
        let first_index = g.checked_mul(ppg_u).ok_or_else(too_big)?;
        for (c, out) in data.iter_mut().enumerate() {
            let chunk_len = glen.checked_mul(bps_u).ok_or_else(too_big)?;
            let end = pos.checked_add(chunk_len).ok_or_else(too_big)?;
            let chunk = data_bytes.get(pos..end).ok_or_else(truncated)?;
            pos = end;
            let keep = n.saturating_sub(first_index).min(glen);
            let scale = scales.get(c).copied().unwrap_or(1.0);
            match data_type {
                DataType::ShortInteger => {
                    for b in chunk.chunks_exact(2).take(keep) {
                        let raw = [b[0], b[1]];
                        let v = if big_endian { i16::from_be_bytes(raw) } else { i16::from_le_bytes(raw) };
                        out.push(f64::from(v) * scale);
                    }
                }
                DataType::FloatingPoint => {
                    for b in chunk.chunks_exact(4).take(keep) {
                        let raw = [b[0], b[1], b[2], b[3]];
                        let v = if big_endian { f32::from_be_bytes(raw) } else { f32::from_le_bytes(raw) };
                        out.push(f64::from(v));
                    }
                }
            }
        }
    }
    Ok(TimeHistory { dt, channels: infos, data, time_type })
}

/// Writes `th` as an RPC-III file at `path`, atomically (temporary file, then rename).
pub fn write_rpc3(path: &Path, th: &TimeHistory, options: &Rpc3WriteOptions) -> Result<(), FormatError> {
    let name = path.display().to_string();
    let bytes = encode_rpc3_named(th, options, &name)?;
    write_atomic(path, &bytes)
}

/// Encodes `th` as the bytes of an RPC-III time-history file.
pub fn encode_rpc3(th: &TimeHistory, options: &Rpc3WriteOptions) -> Result<Vec<u8>, FormatError> {
    encode_rpc3_named(th, options, "<rpc3 output>")
}

fn put_record(out: &mut Vec<u8>, file: &str, key: &str, value: &str) -> Result<(), FormatError> {
    if key.len() >= KEY_BYTES || !key.is_ascii() {
        return Err(FormatError::invalid(file, format!("header key {key} does not fit an RPC-III key field")));
    }
    if value.len() >= VALUE_BYTES || !value.is_ascii() {
        return Err(FormatError::invalid(
            file,
            format!("header key {key} value {value:?} is not ASCII of at most {} bytes", VALUE_BYTES - 1),
        ));
    }
    let mut rec = [0u8; RECORD_BYTES];
    rec[..key.len()].copy_from_slice(key.as_bytes());
    rec[KEY_BYTES..KEY_BYTES + value.len()].copy_from_slice(value.as_bytes());
    out.extend_from_slice(&rec);
    Ok(())
}

fn encode_rpc3_named(th: &TimeHistory, options: &Rpc3WriteOptions, file: &str) -> Result<Vec<u8>, FormatError> {
    th.validate(file)?;
    let n = th.samples();
    let nc = th.n_channels();
    let ppf = match options.pts_per_frame {
        Some(p) => p,
        None if n >= DEFAULT_PTS_PER_FRAME => DEFAULT_PTS_PER_FRAME,
        None => n.max(1).next_power_of_two(),
    };
    if !ppf.is_power_of_two() {
        return Err(FormatError::invalid(file, format!("PTS_PER_FRAME {ppf} is not a power of two")));
    }
    let fpg = options.frames_per_group.unwrap_or(1);
    let ppg = ppf.checked_mul(fpg).filter(|&p| p > 0).ok_or_else(|| {
        FormatError::invalid(file, format!("{fpg} frames per group of {ppf} points is not a usable PTS_PER_GROUP"))
    })?;
    if ppg > MAX_PTS_PER_GROUP {
        return Err(FormatError::invalid(
            file,
            format!("PTS_PER_GROUP {ppg} is more than the {MAX_PTS_PER_GROUP} rigloop writes"),
        ));
    }
    if !(1..=32767).contains(&options.int_full_scale) {
        return Err(FormatError::invalid(
            file,
            format!("INT_FULL_SCALE {} is not between 1 and 32767", options.int_full_scale),
        ));
    }
    let full = f64::from(options.int_full_scale);
    let frames = n.div_ceil(ppf);
    let groups = n.div_ceil(ppg);

    let mut scales = Vec::with_capacity(nc);
    for (c, ch) in th.data.iter().enumerate() {
        let peak = ch.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        match options.data_type {
            DataType::ShortInteger => scales.push(if peak > 0.0 { peak / full } else { 1.0 }),
            DataType::FloatingPoint => {
                if peak > f64::from(f32::MAX) {
                    return Err(FormatError::invalid(
                        file,
                        format!("channel {} reaches {peak}, beyond the range of 32-bit floats", c + 1),
                    ));
                }
                scales.push(1.0)
            }
        }
    }

    let (format, data_type) = (
        match options.endian {
            Endian::Little => "BINARY_IEEE_LITTLE_END",
            Endian::Big => "BINARY_IEEE_BIG_END",
        },
        match options.data_type {
            DataType::ShortInteger => "SHORT_INTEGER",
            DataType::FloatingPoint => "FLOATING_POINT",
        },
    );
    let mut params: Vec<(String, String)> = vec![
        ("FORMAT".into(), format.into()),
        ("NUM_HEADER_BLOCKS".into(), String::new()),
        ("NUM_PARAMS".into(), String::new()),
        ("FILE_TYPE".into(), "TIME_HISTORY".into()),
        ("TIME_TYPE".into(), th.time_type.as_rpc3().into()),
        ("DELTA_T".into(), format_real(th.dt)),
        ("CHANNELS".into(), nc.to_string()),
        ("DATE".into(), date_now()),
        ("OPERATION".into(), "rigloop".into()),
        ("PTS_PER_FRAME".into(), ppf.to_string()),
        ("PTS_PER_GROUP".into(), ppg.to_string()),
        ("FRAMES".into(), frames.to_string()),
        ("SAMPLES".into(), n.to_string()),
        ("DATA_TYPE".into(), data_type.into()),
        ("INT_FULL_SCALE".into(), options.int_full_scale.to_string()),
        ("HALF_FRAMES".into(), "0".into()),
        ("REPEATS".into(), "1".into()),
        ("BYPASS_FILTER".into(), "0".into()),
    ];
    for (c, (info, ch)) in th.channels.iter().zip(&th.data).enumerate() {
        let k = c + 1;
        let max = ch.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let min = ch.iter().copied().fold(f64::INFINITY, f64::min);
        let (max, min) = if ch.is_empty() { (0.0, 0.0) } else { (max, min) };
        params.push((format!("DESC.CHAN_{k}"), info.name.clone()));
        params.push((format!("UNITS.CHAN_{k}"), info.unit.clone()));
        params.push((format!("SCALE.CHAN_{k}"), format_real(scales[c])));
        params.push((format!("UPPER_LIMIT.CHAN_{k}"), format_real(max)));
        params.push((format!("LOWER_LIMIT.CHAN_{k}"), format_real(min)));
        params.push((format!("MAP.CHAN_{k}"), k.to_string()));
    }
    for (key, value) in &options.extra_headers {
        if params.iter().any(|(k, _)| k.eq_ignore_ascii_case(key)) {
            return Err(FormatError::invalid(file, format!("header key {key} is one the writer sets itself")));
        }
        params.push((key.clone(), value.clone()));
    }
    let nhb = params.len().div_ceil(4);
    params[1].1 = nhb.to_string();
    params[2].1 = params.len().to_string();

    let header_len = nhb * BLOCK_BYTES;
    let bps = match options.data_type {
        DataType::ShortInteger => 2,
        DataType::FloatingPoint => 4,
    };
    let data_len = groups
        .checked_mul(ppg)
        .and_then(|p| p.checked_mul(nc))
        .and_then(|p| p.checked_mul(bps))
        .ok_or_else(|| FormatError::invalid(file, "the time history is too large to encode"))?;
    let mut out = Vec::with_capacity(header_len + data_len);
    for (k, v) in &params {
        put_record(&mut out, file, k, v)?;
    }
    out.resize(header_len, 0);

    for g in 0..groups {
        for (c, ch) in th.data.iter().enumerate() {
            let start = g * ppg;
            for i in start..start + ppg {
                let x = ch.get(i).copied().unwrap_or(0.0);
                match options.data_type {
                    DataType::ShortInteger => {
                        let q = (x / scales[c]).round().clamp(-full, full) as i16;
                        out.extend_from_slice(&match options.endian {
                            Endian::Little => q.to_le_bytes(),
                            Endian::Big => q.to_be_bytes(),
                        });
                    }
                    DataType::FloatingPoint => {
                        let f = x as f32;
                        out.extend_from_slice(&match options.endian {
                            Endian::Little => f.to_le_bytes(),
                            Endian::Big => f.to_be_bytes(),
                        });
                    }
                }
            }
        }
    }
    Ok(out)
}

/// Formats a real header value in the form every RPC-III reader accepts: a mantissa that always
/// has a decimal point, an upper-case `E`, a signed exponent of at least two digits
/// (`5.0E-03`, `-1.25E+02`, `0.0E+00`).
///
/// The mantissa holds the shortest digits that read back as exactly `v`, so a value written and
/// read again is bit-identical. Readers that treat a value without a `.` as an integer (and so
/// reject Rust's `5e-3`) read this form as a float. Non-finite values never reach the writer
/// (the history is validated first); they are written as `0.0E+00` rather than as text no reader
/// parses.
pub fn format_real(v: f64) -> String {
    if !v.is_finite() {
        return "0.0E+00".to_string();
    }
    // Rust's `{:E}` is the shortest round-trip form, e.g. "5E-3", "-1.25E2", "0E0".
    let raw = format!("{v:E}");
    let (mantissa, exponent) = raw.split_once('E').unwrap_or((raw.as_str(), "0"));
    let exp: i32 = exponent.parse().unwrap_or(0);
    let dot = if mantissa.contains('.') { "" } else { ".0" };
    let sign = if exp < 0 { '-' } else { '+' };
    format!("{mantissa}{dot}E{sign}{:02}", exp.unsigned_abs())
}

/// The current UTC time as `DD-Mon-YYYY HH:MM:SS`, for the `DATE` key.
fn date_now() -> String {
    let t = crate::clock::UtcTime::now();
    const MONTHS: [&str; 12] = ["Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec"];
    let mon = MONTHS.get((t.month as usize).wrapping_sub(1)).copied().unwrap_or("Jan");
    format!("{:02}-{mon}-{} {:02}:{:02}:{:02}", t.day, t.year, t.hour, t.minute, t.second)
}
