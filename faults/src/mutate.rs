//! Bad inputs made from good ones: random bytes, cuts and flips of a file, random values
//! in random fields of a JSON document (numbers out of every range, wrong types, missing
//! and unknown keys, long and deep arrays), damaged safetensors headers, and generated
//! flag values. Seeded: input `i` of seed `s` is the same on every run.

use rand_chacha::ChaCha8Rng;
use rand_core::{Rng as _, SeedableRng};
use serde_json::{Map, Value};

/// A seeded source of choices.
#[derive(Debug, Clone)]
pub struct Rng(ChaCha8Rng);

impl Rng {
    /// The generator of input `index` of `seed`.
    pub fn new(seed: u64, index: u64) -> Self {
        let mut r = ChaCha8Rng::seed_from_u64(seed);
        r.set_stream(index);
        Self(r)
    }

    /// A number in `0..n` (0 when `n` is 0).
    pub fn below(&mut self, n: usize) -> usize {
        if n == 0 { 0 } else { (self.0.next_u64() % n as u64) as usize }
    }

    /// A raw 64-bit draw.
    pub fn bits(&mut self) -> u64 {
        self.0.next_u64()
    }

    /// True with probability `p`.
    pub fn chance(&mut self, p: f64) -> bool {
        ((self.0.next_u64() >> 11) as f64 / (1u64 << 53) as f64) < p
    }

    /// One of `items`.
    pub fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
}

/// Text spliced into a document where no JSON value can say it (`1e999`, `NaN`): a
/// string `@@RAW:text@@` that [`to_text`] turns into the bare text.
const RAW: &str = "@@RAW:";

fn raw(text: &str) -> Value {
    Value::String(format!("{RAW}{text}@@"))
}

/// The document as text, raw splices included: in one pass (a long array of splices,
/// replaced one at a time in the whole text, took minutes).
pub fn to_text(v: &Value) -> String {
    let s = serde_json::to_string(v).unwrap_or_default();
    let open = format!("\"{RAW}");
    let (mut out, mut rest) = (String::with_capacity(s.len()), s.as_str());
    while let Some(start) = rest.find(&open) {
        let Some(len) = rest[start + 1..].find("@@\"") else { break };
        out.push_str(&rest[..start]);
        out.push_str(&rest[start + 1 + RAW.len()..start + 1 + len]);
        rest = &rest[start + len + 4..];
    }
    out.push_str(rest);
    out
}

/// A number meant to break whatever reads it: out of every integer and float range,
/// negative, zero, tiny, fractional where a count is expected, or not a number at all.
pub fn nasty_number(rng: &mut Rng) -> Value {
    match rng.below(8) {
        0 => raw(rng.pick::<&str>(&[
            "1e999",
            "-1e999",
            "NaN",
            "Infinity",
            "-0",
            "1e-400",
            "18446744073709551616",
            "-9223372036854775809",
            "340282366920938463463374607431768211456",
            "0.0000000000000000000000001",
        ])),
        1 => Value::from(*rng.pick(&[0u64, 1, 2, 255, 256, 65535, 65536, 4_294_967_295, 4_294_967_296, u64::MAX])),
        2 => Value::from(*rng.pick(&[-1i64, -2, -1000, i64::MIN, i64::MAX])),
        3 => Value::from(*rng.pick(&[1e300, -1e300, 1e12, 1e19, 1e-300, 0.5, -0.5, 1e308, f64::MIN_POSITIVE])),
        4 => {
            // Any magnitude, either sign.
            let e = rng.below(700) as i32 - 350;
            let m = (rng.bits() >> 11) as f64 / (1u64 << 53) as f64;
            let v = m * 10f64.powi(e) * if rng.chance(0.5) { -1.0 } else { 1.0 };
            if v.is_finite() { Value::from(v) } else { Value::from(0.0) }
        }
        5 => Value::from(rng.bits() >> rng.below(64)),
        6 => Value::from(rng.below(20) as u64),
        _ => Value::from(-(rng.below(20) as i64) - 1),
    }
}

/// Any value: a nasty number, or the wrong type.
pub fn nasty_value(rng: &mut Rng) -> Value {
    match rng.below(10) {
        0..=3 => nasty_number(rng),
        4 => Value::Null,
        5 => Value::Bool(rng.chance(0.5)),
        6 => Value::String(
            rng.pick(&["", "x", "NaN", "inf", "rover", "pdg", "../../etc/passwd", "\u{0}", "ü\u{202e}", "-1"])
                .to_string(),
        ),
        7 => Value::Array(Vec::new()),
        8 => Value::Object(Map::new()),
        _ => {
            // A long array, or a deep one.
            if rng.chance(0.5) {
                let n = *rng.pick(&[1usize, 3, 100, 10_000, 200_000]);
                let x = nasty_number(rng);
                Value::Array(vec![x; n])
            } else {
                let mut v = Value::from(1);
                for _ in 0..*rng.pick(&[10usize, 200, 5000]) {
                    v = Value::Array(vec![v]);
                }
                v
            }
        }
    }
}

/// The most values an array grows by in one change.
const MAX_GROWN: usize = 1_000_000;

/// The values in `v`, itself included.
fn size(v: &Value) -> usize {
    match v {
        Value::Array(a) => 1 + a.iter().map(size).sum::<usize>(),
        Value::Object(m) => 1 + m.values().map(size).sum::<usize>(),
        _ => 1,
    }
}

/// Paths to every value of `v` (object keys and array indices), arrays sampled.
fn paths(v: &Value, here: &mut Vec<Step>, out: &mut Vec<Vec<Step>>, rng: &mut Rng) {
    out.push(here.clone());
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                here.push(Step::Key(k.clone()));
                paths(x, here, out, rng);
                here.pop();
            }
        }
        Value::Array(a) if !a.is_empty() => {
            // A few elements: the first, the last, one at random.
            let mut idx = vec![0, a.len() - 1, rng.below(a.len())];
            idx.dedup();
            for i in idx {
                here.push(Step::Index(i));
                paths(&a[i], here, out, rng);
                here.pop();
            }
        }
        _ => {}
    }
}

#[derive(Debug, Clone)]
enum Step {
    Key(String),
    Index(usize),
}

fn at<'a>(v: &'a mut Value, path: &[Step]) -> Option<&'a mut Value> {
    let mut cur = v;
    for s in path {
        cur = match (s, cur) {
            (Step::Key(k), Value::Object(m)) => m.get_mut(k)?,
            (Step::Index(i), Value::Array(a)) => a.get_mut(*i)?,
            _ => return None,
        };
    }
    Some(cur)
}

/// `v` with one to three random changes: a value replaced (by a nasty one, or a number
/// nudged), a key removed or added, an array cut, emptied or grown.
pub fn mutate_json(rng: &mut Rng, v: &Value) -> Value {
    let mut v = v.clone();
    for _ in 0..1 + rng.below(3) {
        let mut all = Vec::new();
        paths(&v, &mut Vec::new(), &mut all, rng);
        let path = rng.pick(&all).clone();
        let Some(target) = at(&mut v, &path) else { continue };
        match rng.below(7) {
            0..=2 => *target = nasty_value(rng),
            3 => {
                if let Some(x) = target.as_f64() {
                    *target = Value::from(x * *rng.pick(&[-1.0, 0.0, 1e6, 1e-6, 2.0, 1e300]) + 0.0);
                } else {
                    *target = nasty_number(rng);
                }
            }
            4 => match target {
                Value::Object(m) if !m.is_empty() => {
                    let keys: Vec<String> = m.keys().cloned().collect();
                    m.remove(rng.pick(&keys));
                }
                Value::Object(m) => {
                    m.insert("unknown".into(), nasty_value(rng));
                }
                other => *other = nasty_value(rng),
            },
            5 => match target {
                Value::Array(a) if !a.is_empty() => {
                    let n = rng.below(a.len());
                    a.truncate(n);
                }
                other => *other = Value::Array(vec![]),
            },
            _ => match target {
                Value::Array(a) if !a.is_empty() => {
                    let x = a[rng.below(a.len())].clone();
                    // At most MAX_GROWN values in all: 5000 copies of a long array (an
                    // earlier change's) were 10^9 values, 32 GB.
                    let n = (*rng.pick(&[1usize, 2, 50, 5000])).min((MAX_GROWN / size(&x)).max(1));
                    a.extend(std::iter::repeat_n(x, n));
                }
                Value::Object(m) => {
                    m.insert(format!("extra{}", rng.below(100)), nasty_value(rng));
                }
                other => *other = nasty_value(rng),
            },
        }
    }
    v
}

/// `bytes` damaged: replaced by random bytes, cut, flipped here and there, or with bytes
/// inserted.
pub fn mutate_bytes(rng: &mut Rng, bytes: &[u8]) -> Vec<u8> {
    match rng.below(4) {
        0 => (0..rng.below(4096)).map(|_| rng.bits() as u8).collect(),
        1 => bytes[..rng.below(bytes.len() + 1)].to_vec(),
        2 => {
            let mut b = bytes.to_vec();
            for _ in 0..1 + rng.below(8) {
                if !b.is_empty() {
                    let i = rng.below(b.len());
                    b[i] ^= 1 << rng.below(8);
                }
            }
            b
        }
        _ => {
            let mut b = bytes.to_vec();
            let i = rng.below(b.len() + 1);
            let junk: Vec<u8> = (0..1 + rng.below(64)).map(|_| rng.bits() as u8).collect();
            b.splice(i..i, junk);
            b
        }
    }
}

/// A bad version of a JSON file: damaged bytes a quarter of the time, else its document
/// with random field values.
pub fn mutate_json_file(rng: &mut Rng, text: &str) -> Vec<u8> {
    match serde_json::from_str::<Value>(text) {
        Ok(v) if !rng.chance(0.25) => to_text(&mutate_json(rng, &v)).into_bytes(),
        _ => mutate_bytes(rng, text.as_bytes()),
    }
}

/// A bad version of a JSON-lines file: one line's fields changed, a line of garbage or a
/// blank line added, lines dropped, or damaged bytes.
pub fn mutate_jsonl_file(rng: &mut Rng, text: &str) -> Vec<u8> {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    if lines.is_empty() || rng.chance(0.2) {
        return mutate_bytes(rng, text.as_bytes());
    }
    match rng.below(4) {
        0 | 1 => {
            let i = rng.below(lines.len());
            if let Ok(v) = serde_json::from_str::<Value>(&lines[i]) {
                lines[i] = to_text(&mutate_json(rng, &v));
            }
        }
        2 => {
            let i = rng.below(lines.len() + 1);
            let junk = if rng.chance(0.5) {
                String::from_utf8_lossy(&mutate_bytes(rng, b"{}")).replace('\n', " ")
            } else {
                to_text(&nasty_value(rng))
            };
            lines.insert(i, junk);
        }
        _ => {
            let keep = rng.below(lines.len());
            lines.truncate(keep);
            if rng.chance(0.5) {
                // A torn last line.
                let v = text.lines().nth(keep).unwrap_or("").as_bytes();
                lines.push(String::from_utf8_lossy(&v[..rng.below(v.len() + 1)]).into_owned());
            }
        }
    }
    let mut s = lines.join("\n");
    if rng.chance(0.8) {
        s.push('\n');
    }
    s.into_bytes()
}

/// A bad safetensors file: damaged bytes, a header of another length, or its header's
/// fields (dtype, shape, offsets) changed.
pub fn mutate_safetensors(rng: &mut Rng, bytes: &[u8]) -> Vec<u8> {
    let header_len = bytes.get(..8).map(|b| u64::from_le_bytes(b.try_into().unwrap_or([0; 8])) as usize);
    let Some(n) = header_len.filter(|&n| 8 + n <= bytes.len()) else { return mutate_bytes(rng, bytes) };
    match rng.below(4) {
        0 => mutate_bytes(rng, bytes),
        1 => {
            let mut b = bytes.to_vec();
            let len =
                *rng.pick(&[0u64, 1, 7, u64::MAX, u64::MAX / 2, (n as u64) + 1, (n as u64).saturating_sub(1), 1 << 40]);
            b[..8].copy_from_slice(&len.to_le_bytes());
            b
        }
        _ => {
            let header = String::from_utf8_lossy(&bytes[8..8 + n]).into_owned();
            let new = match serde_json::from_str::<Value>(&header) {
                Ok(v) => to_text(&mutate_json(rng, &v)).into_bytes(),
                Err(_) => mutate_bytes(rng, header.as_bytes()),
            };
            let mut b = (new.len() as u64).to_le_bytes().to_vec();
            b.extend_from_slice(&new);
            b.extend_from_slice(&bytes[8 + n..]);
            b
        }
    }
}

/// A generated value for a flag: numbers of every range and form, words, empty, very
/// long, control characters.
pub fn flag_value(rng: &mut Rng) -> String {
    match rng.below(10) {
        0 => rng
            .pick(&[
                "",
                " ",
                "-",
                "--",
                "nan",
                "NaN",
                "inf",
                "-inf",
                "infinity",
                "1e309",
                "-1e309",
                "1e300",
                "-1e300",
                "1e-300",
                "-0",
                "0",
                "-1",
                "0x10",
                "1_000",
                "1,5",
                "+5",
                " 5",
                "5 ",
                "1e",
                "e5",
                ".",
                "abc",
                "ü",
                "\u{7f}",
                "18446744073709551616",
                "4294967296",
                "4294967295",
                "-9223372036854775809",
            ])
            .to_string(),
        1 => format!("{}", rng.bits()),
        2 => format!("-{}", rng.bits() >> rng.below(64)),
        3 => {
            let e = rng.below(800) as i32 - 400;
            format!("{}e{e}", (rng.bits() % 1000) as f64 / 100.0)
        }
        4 => format!("{}", (rng.bits() >> 11) as f64 / (1u64 << 53) as f64 * 10f64.powi(rng.below(40) as i32 - 20)),
        5 => format!("{}", rng.below(10)),
        6 => "9".repeat(1 + rng.below(400)),
        7 => (0..1 + rng.below(30)).map(|_| char::from(32 + (rng.bits() % 95) as u8)).collect(),
        8 => format!("{}=", rng.pick(&["r_dist", "x", "", "=", "r_dist=1"])) + &flag_value_simple(rng),
        _ => format!("{}", -(rng.below(1000) as i64)),
    }
}

fn flag_value_simple(rng: &mut Rng) -> String {
    rng.pick(&["nan", "1e300", "-1", "0", "", "x", "1e-300", "inf"]).to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn raw_splices_become_bare_text_and_inputs_are_seeded() {
        let v = serde_json::json!({"a": raw("1e999"), "b": [raw("NaN"), 1]});
        assert_eq!(to_text(&v), r#"{"a":1e999,"b":[NaN,1]}"#);
        let doc = serde_json::json!({"theta": [1.0, 2.0, 3.0], "problem": "rover"});
        let a = mutate_json(&mut Rng::new(7, 3), &doc);
        let b = mutate_json(&mut Rng::new(7, 3), &doc);
        assert_eq!(a, b, "the same input for the same seed and index");
        // Some of many mutations differ from the original: the mutator does change things.
        let changed = (0..50).filter(|&i| mutate_json(&mut Rng::new(1, i), &doc) != doc).count();
        assert!(changed > 40, "{changed}");
    }

    /// The text of the one-pass [`to_text`] is that of replacing the splices one at a
    /// time, as it was done before.
    #[test]
    fn raw_splices_in_one_pass_as_one_at_a_time() {
        let before = |v: &Value| {
            let mut s = serde_json::to_string(v).unwrap_or_default();
            while let Some(start) = s.find(&format!("\"{RAW}")) {
                let Some(len) = s[start + 1..].find("@@\"") else { break };
                let inner = s[start + 1 + RAW.len()..start + 1 + len].to_string();
                s.replace_range(start..start + len + 4, &inner);
            }
            s
        };
        let doc = serde_json::json!({"theta": [1.0, 2.0, 3.0], "problem": "rover", "n": {"k": [7, "x"]}});
        for i in 0..300 {
            let v = mutate_json(&mut Rng::new(5, i), &doc);
            assert_eq!(to_text(&v), before(&v), "input {i}");
        }
        let torn = serde_json::json!([raw("1e999"), "@@RAW:no end"]);
        assert_eq!(to_text(&torn), before(&torn));
    }

    /// An instance file of the property tests whose three changes grew an array by 5000
    /// copies of a 200,000-long one (32 GB, and the kernel killed the test): the growth
    /// is bounded now.
    #[test]
    fn an_array_grows_by_a_bounded_number_of_values() {
        let text = r#"{"problem":"rover","theta":[0.41815083085312366,-0.0681565554207797,1.251253896397973,-0.1759315337463313,0.24421695744890423,-0.008137009155228109,-1.5374603099211908,5.058464455333812,2.1738097916427668,-0.29983053854500674,1.1731176756334611,-0.9435084896346878,3.4609284958857556,-0.5036936312954261,1.9031073220841175,-0.5809421063751105,3.0734469897800647,-0.5222901297866626,2.2250221003270494],"r_dist":0.075}"#;
        let out = mutate_json_file(&mut Rng::new(8806761434348767531, 0), text);
        assert!(out.len() < 100_000_000, "{} bytes", out.len());
    }
}
