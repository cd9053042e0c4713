//! [`BertEmbeddings`]: word + position + token-type embeddings, then LayerNorm.

use burn::module::Module;
use burn::nn::{Embedding, LayerNorm};
use burn::tensor::{Int, Tensor};

/// The input layer of BERT (`embeddings.*` in Hugging Face checkpoints).
#[derive(Module, Debug)]
pub struct BertEmbeddings {
    /// Word-piece table `[vocab_size, hidden]`.
    pub word_embeddings: Embedding,
    /// Absolute position table `[max_position_embeddings, hidden]`.
    pub position_embeddings: Embedding,
    /// Segment table `[type_vocab_size, hidden]`.
    pub token_type_embeddings: Embedding,
    /// Final normalisation (`embeddings.LayerNorm`).
    pub layer_norm: LayerNorm,
}

impl BertEmbeddings {
    /// Sums the three embeddings and normalises.
    ///
    /// # Shapes
    /// - `input_ids`, `token_type_ids`: `[batch, seq]`
    /// - output: `[batch, seq, hidden]`
    pub fn forward(&self, input_ids: Tensor<2, Int>, token_type_ids: Tensor<2, Int>) -> Tensor<3> {
        let [batch, seq] = input_ids.dims();
        let device = input_ids.device();
        let positions = Tensor::<1, Int>::arange(0..seq as i64, &device)
            .reshape([1, seq])
            .expand([batch, seq]);
        let x = self.word_embeddings.forward(input_ids)
            + self.position_embeddings.forward(positions)
            + self.token_type_embeddings.forward(token_type_ids);
        self.layer_norm.forward(x)
    }
}
