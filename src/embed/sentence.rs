//! What every transformer sentence encoder here shares: its tokenizer, padding a batch, and
//! grouping texts by length into batches ([`MiniLm`](super::MiniLm), [`Mpnet`](super::Mpnet)).

use std::path::Path;

use burn::tensor::Tensor;
use tokenizers::{Encoding, Tokenizer, TruncationParams};

use super::EmbedError;

/// Loads `tokenizer.json`, with its shipped fixed padding removed (batches are padded to their
/// longest member) and truncation at `max_seq_len` tokens, special tokens included.
pub(crate) fn load_tokenizer(path: &Path, max_seq_len: usize) -> Result<Tokenizer, EmbedError> {
    let tok_err = |message: String| EmbedError::Tokenizer {
        path: path.to_path_buf(),
        message,
    };
    let mut tokenizer = Tokenizer::from_file(path).map_err(|e| tok_err(e.to_string()))?;
    tokenizer.with_padding(None);
    tokenizer
        .with_truncation(Some(TruncationParams {
            max_length: max_seq_len,
            ..TruncationParams::default()
        }))
        .map_err(|e| tok_err(e.to_string()))?;
    Ok(tokenizer)
}

/// Checks the two batching settings every encoder config has.
pub(crate) fn check_batching(max_seq_len: usize, max_batch: usize) -> Result<(), EmbedError> {
    if max_seq_len < 2 {
        return Err(EmbedError::InvalidConfig {
            field: "max_seq_len",
            message: format!("must be at least 2 (the start and end tokens), got {max_seq_len}"),
        });
    }
    if max_batch == 0 {
        return Err(EmbedError::InvalidConfig {
            field: "max_batch",
            message: "must be at least 1".into(),
        });
    }
    Ok(())
}

/// A batch of token sequences padded (at the end) to the longest, row-major `[batch, seq]`.
pub(crate) struct PaddedBatch {
    /// Token ids, `pad_id` at padding.
    pub ids: Vec<i64>,
    /// Token type ids, 0 at padding.
    pub types: Vec<i64>,
    /// 1 at real tokens, 0 at padding.
    pub mask: Vec<i64>,
    /// Rows.
    pub batch: usize,
    /// Columns.
    pub seq: usize,
}

impl PaddedBatch {
    /// Pads `encodings` with `pad_id`.
    pub fn new(encodings: &[&Encoding], pad_id: i64) -> Self {
        let batch = encodings.len();
        let seq = encodings.iter().map(|e| e.len()).max().unwrap_or(0);
        let mut ids = vec![pad_id; batch * seq];
        let mut types = vec![0i64; batch * seq];
        let mut mask = vec![0i64; batch * seq];
        for (row, e) in encodings.iter().enumerate() {
            let at = row * seq;
            for (j, ((&id, &ty), &m)) in e
                .get_ids()
                .iter()
                .zip(e.get_type_ids())
                .zip(e.get_attention_mask())
                .enumerate()
            {
                ids[at + j] = i64::from(id);
                types[at + j] = i64::from(ty);
                mask[at + j] = i64::from(m);
            }
        }
        Self {
            ids,
            types,
            mask,
            batch,
            seq,
        }
    }
}

/// The rows of a pooled `[batch, dim]` tensor.
pub(crate) fn rows(pooled: Tensor<2>, dim: usize) -> Result<Vec<Vec<f32>>, EmbedError> {
    let flat: Vec<f32> =
        pooled
            .into_data()
            .try_into_vec_as::<f32>()
            .map_err(|e| EmbedError::Readback {
                message: format!("{e:?}"),
            })?;
    Ok(flat.chunks(dim).map(<[f32]>::to_vec).collect())
}

fn shorten(text: &str) -> String {
    text.chars().take(60).collect()
}

/// Tokenizes every text, groups texts of similar token length (stable sort, so the grouping
/// depends only on the inputs) into batches of at most `max_batch`, runs `embed_padded` on
/// each and returns the vectors in input order.
pub(crate) fn embed_grouped(
    tokenizer: &Tokenizer,
    texts: &[&str],
    max_batch: usize,
    embed_padded: impl Fn(&[&Encoding]) -> Result<Vec<Vec<f32>>, EmbedError>,
) -> Result<Vec<Vec<f32>>, EmbedError> {
    let encodings = texts
        .iter()
        .map(|t| {
            tokenizer
                .encode(*t, true)
                .map_err(|e| EmbedError::Tokenize {
                    text: shorten(t),
                    message: e.to_string(),
                })
        })
        .collect::<Result<Vec<Encoding>, _>>()?;
    let mut order: Vec<usize> = (0..texts.len()).collect();
    order.sort_by_key(|&i| encodings[i].len());
    let mut out = vec![Vec::new(); texts.len()];
    for chunk in order.chunks(max_batch) {
        let group: Vec<&Encoding> = chunk.iter().map(|&i| &encodings[i]).collect();
        for (&i, v) in chunk.iter().zip(embed_padded(&group)?) {
            out[i] = v;
        }
    }
    Ok(out)
}
