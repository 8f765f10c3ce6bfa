// SAC's terms and their gradients for plain-MLP networks, as one C++ call each way (rus_coach/losses/native_sac.py).
//
// The same ATen operations, in the same order, as FusedSACLoss with hand_backward (fused_sac.py, mlp_stack.py)
// and CoachedSACLoss's KL term (policy_kl.py): the actor over s and s' as one stack, the N critics over (s, a)
// and (s, a~) as one stack whose (s, a~) rows are the (s, a) rows' first-layer product plus (a~ - a) W_a, the
// target's draw first and then the actor's, from torch's default generator. What changes is who runs them: no
// Python between the operations and no autograd graph. SacStep::forward keeps what the backward needs;
// SacStep::backward takes the four loss terms' incoming gradients (autograd's grad_outputs) and returns the
// gradients of the actor's, the critics' and the temperature's parameters.

#include <torch/extension.h>

#include <cmath>
#include <vector>

namespace {

using at::Tensor;

// One MLP's parameters: per layer weight, bias, and LayerNorm weight and bias (undefined tensors without a norm).
struct Layers {
  std::vector<Tensor> weight, bias, norm_weight, norm_bias;
  std::vector<double> eps;          // the LayerNorm's eps, < 0 without a norm
  std::vector<int64_t> activation;  // hidden layers: 0 ReLU, 1 Tanh
  bool stacked = false;             // weights [N, out, in] (the critics), else [out, in]

  size_t size() const { return weight.size(); }
  bool has_norm(size_t i) const { return eps[i] >= 0; }
};

Layers make_layers(const std::vector<Tensor>& flat, const std::vector<double>& eps,
                   const std::vector<int64_t>& activation) {
  TORCH_CHECK(flat.size() == 4 * eps.size(), "native SAC: 4 tensors per layer expected, got ", flat.size(),
              " for ", eps.size(), " layers");
  TORCH_CHECK(activation.size() + 1 == eps.size(), "native SAC: one activation per hidden layer expected");
  Layers layers;
  for (size_t i = 0; i < eps.size(); ++i) {
    layers.weight.push_back(flat[4 * i]);
    layers.bias.push_back(flat[4 * i + 1]);
    layers.norm_weight.push_back(flat[4 * i + 2]);
    layers.norm_bias.push_back(flat[4 * i + 3]);
  }
  layers.eps = eps;
  layers.activation = activation;
  layers.stacked = layers.weight[0].dim() == 3;
  return layers;
}

Tensor expand_rows(const Tensor& t, bool stacked) { return stacked ? t.unsqueeze(-2) : t; }

Tensor linear(const Tensor& h, const Tensor& weight, const Tensor& bias, bool stacked) {
  if (stacked) return at::baddbmm(bias.unsqueeze(-2), h, weight.transpose(-1, -2));
  return at::addmm(bias, h, weight.t());
}

// What a stack's backward needs of its forward (mlp_stack._MLPStack's ctx.layers).
struct StackTape {
  std::vector<Tensor> inputs, normed, pre_norm, mean, rstd, act_out;
};

// mlp_stack._MLPStack.forward: the stack on x, and where port_cols >= 0 (input_repeats_weight_rows) the port's
// rows after x's: their first layer is x's product plus (port - x[:, port_cols]) W[:, port_cols]^T.
Tensor stack_forward(const Layers& L, const Tensor& x, const Tensor& port, int64_t port_col, StackTape& tape) {
  const bool stacked = L.stacked;
  Tensor h = (stacked && x.dim() == 2) ? x.expand({L.weight[0].size(0), x.size(0), x.size(1)}) : x;
  Tensor y;
  for (size_t i = 0; i < L.size(); ++i) {
    tape.inputs.push_back(h);
    y = linear(h, L.weight[i], L.bias[i], stacked);
    if (i == 0 && port.defined()) {
      const int64_t width = port.size(-1);
      Tensor delta = port - x.narrow(-1, port_col, width);
      Tensor port_weight = L.weight[0].narrow(-1, port_col, width).transpose(-1, -2);
      if (stacked && delta.dim() == 2) delta = delta.expand({L.weight[0].size(0), delta.size(0), delta.size(1)});
      Tensor port_rows = stacked ? at::baddbmm(y, delta, port_weight) : at::addmm(y, delta, port_weight);
      y = at::cat({y, port_rows}, -2);
    }
    if (i + 1 == L.size()) break;
    if (L.has_norm(i)) {
      auto [y_hat, mean, rstd] = at::native_layer_norm(y, {y.size(-1)}, {}, {}, L.eps[i]);
      tape.normed.push_back(y_hat);
      tape.pre_norm.push_back(y);
      tape.mean.push_back(mean);
      tape.rstd.push_back(rstd);
      y = at::addcmul(expand_rows(L.norm_bias[i], stacked), y_hat, expand_rows(L.norm_weight[i], stacked));
    } else {
      for (auto* list : {&tape.normed, &tape.pre_norm, &tape.mean, &tape.rstd}) list->push_back(Tensor());
    }
    h = L.activation[i] == 0 ? y.relu_() : y.tanh_();  // y is this layer's own
    tape.act_out.push_back(h);
  }
  return y;
}

// mlp_stack._MLPStack.backward: the weights' gradients from rows [0, weight_rows) and, where port_rows > 0, the
// port's gradient from the rows after them (summed over the stacked networks). grads: 4 per layer, in order.
std::vector<Tensor> stack_backward(const Layers& L, StackTape& tape, Tensor grad, int64_t weight_rows,
                                   int64_t port_col, int64_t port_width, bool port_rows, Tensor* port_grad) {
  const bool stacked = L.stacked;
  auto rows = [&](const Tensor& t) { return t.narrow(-2, 0, weight_rows); };
  if (!port_rows) {  // only the weight rows go back
    grad = rows(grad);
    for (auto* list : {&tape.inputs, &tape.normed, &tape.pre_norm, &tape.mean, &tape.rstd, &tape.act_out})
      for (auto& t : *list)
        if (t.defined()) t = rows(t);
  }
  std::vector<Tensor> grads(4 * L.size());
  for (int64_t i = static_cast<int64_t>(L.size()) - 1; i >= 0; --i) {
    Tensor g_rows = port_rows ? rows(grad) : grad;
    Tensor h_rows = port_rows ? rows(tape.inputs[i]) : tape.inputs[i];
    grads[4 * i] = at::matmul(g_rows.transpose(-1, -2), h_rows);
    grads[4 * i + 1] = g_rows.sum(-2);
    if (i == 0) {
      if (port_rows) {  // (W_port^T grad^T)^T, as mlp_stack.py takes it (the narrow product is faster so)
        Tensor w = L.weight[0].narrow(-1, port_col, port_width);
        Tensor g_port = grad.narrow(-2, weight_rows, grad.size(-2) - weight_rows);
        Tensor g = at::matmul(w.transpose(-1, -2), g_port.transpose(-1, -2)).transpose(-1, -2);
        *port_grad = stacked ? g.sum(0) : g;
      }
      break;
    }
    // mlp_stack._input_grad: a one-output layer's product is the broadcast product (the same numbers)
    grad = L.weight[i].size(-2) == 1 ? grad * L.weight[i] : at::matmul(grad, L.weight[i]);
    const size_t k = static_cast<size_t>(i - 1);
    if (L.activation[k] == 0) {
      at::threshold_backward_out(grad, grad, tape.act_out[k], 0);  // in place: grad is the product's own
    } else {
      grad = at::tanh_backward(grad, tape.act_out[k]);
    }
    if (L.has_norm(k)) {
      Tensor g_rows_k = port_rows ? rows(grad) : grad;
      Tensor normed_rows = port_rows ? rows(tape.normed[k]) : tape.normed[k];
      grads[4 * k + 2] = (g_rows_k * normed_rows).sum(-2);
      grads[4 * k + 3] = g_rows_k.sum(-2);
      grad = grad * expand_rows(L.norm_weight[k], stacked);
      grad = std::get<0>(at::native_layer_norm_backward(grad, tape.pre_norm[k], {grad.size(-1)}, tape.mean[k],
                                                        tape.rstd[k], {}, {}, {true, false, false}));
    }
  }
  return grads;
}

// fused_sac._run_plan (stacked): the target critics, no gradient.
Tensor plain_forward(const Layers& L, const Tensor& x) {
  Tensor h = L.stacked ? x.expand({L.weight[0].size(0), x.size(0), x.size(1)}) : x;
  for (size_t i = 0; i < L.size(); ++i) {
    h = linear(h, L.weight[i], L.bias[i], L.stacked);
    if (i + 1 == L.size()) break;
    if (L.has_norm(i)) {
      h = at::layer_norm(h, {h.size(-1)}, {}, {}, L.eps[i]);
      h = h * expand_rows(L.norm_weight[i], L.stacked) + expand_rows(L.norm_bias[i], L.stacked);
    }
    h = L.activation[i] == 0 ? h.relu_() : h.tanh_();  // h is this layer's own output
  }
  return h;
}

// The critics' input: the state columns with the action at column action_col.
Tensor with_action(const Tensor& state, const Tensor& action, int64_t action_col) {
  std::vector<Tensor> parts;
  if (action_col > 0) parts.push_back(state.narrow(-1, 0, action_col));
  parts.push_back(action);
  if (action_col < state.size(-1)) parts.push_back(state.narrow(-1, action_col, state.size(-1) - action_col));
  return at::cat(parts, -1);
}

// fused_sac.PolicyPlan.rsample_and_log_prob: one standard-normal draw, loc + eps * scale, the safe tanh, the
// Normal log-density minus the tanh log-Jacobian.
struct Draw {
  Tensor eps, preimage, action, log_prob;
};

Draw tanh_normal_draw(const Tensor& loc, const Tensor& scale) {
  Draw d;
  d.eps = at::empty(loc.sizes(), loc.options()).normal_();
  d.preimage = loc + d.eps * scale;
  const double lim = 1.0 - 1e-6;  // torch.finfo(float32).resolution, as safetanh_noeps clamps
  d.action = d.preimage.tanh().clamp(-lim, lim);
  Tensor normal = -((d.preimage - loc).pow(2)) / (2 * scale.pow(2)) - scale.log() - std::log(std::sqrt(2 * M_PI));
  Tensor log_det = 2.0 * (std::log(2.0) - d.preimage - at::softplus(-2.0 * d.preimage));
  d.log_prob = normal.sum(-1) - log_det.sum(-1);
  return d;
}

class SacStep {
 public:
  // Returns loss_actor, loss_qvalue, loss_alpha, loss_coach_kl, coach_kl, |TD error| per row, log pi(a~ | s).
  std::vector<Tensor> forward(const Tensor& actor_in, const Tensor& next_actor_in, const Tensor& critic_state,
                              const Tensor& next_critic_state, const Tensor& action, int64_t action_col,
                              const Tensor& reward, const Tensor& not_terminated,
                              const std::vector<Tensor>& actor_params, const std::vector<double>& actor_eps,
                              const std::vector<int64_t>& actor_acts, const std::vector<Tensor>& critic_params,
                              const std::vector<Tensor>& target_params, const std::vector<double>& critic_eps,
                              const std::vector<int64_t>& critic_acts, int64_t loss_function, const Tensor& alpha,
                              const Tensor& log_alpha, double target_entropy, double gamma, double softplus_bias, double softplus_min,
                              double scale_lb, const std::optional<Tensor>& coach_loc,
                              const std::optional<Tensor>& coach_scale, const std::optional<Tensor>& coach_mask,
                              double kl_coef) {
    at::NoGradGuard no_grad;  // (below-autograd dispatch would hide the backward's products from Python modes)
    actor_ = make_layers(actor_params, actor_eps, actor_acts);
    critic_ = make_layers(critic_params, critic_eps, critic_acts);
    Layers target = make_layers(target_params, critic_eps, critic_acts);
    rows_ = actor_in.size(0);
    action_col_ = action_col;
    action_width_ = action.size(-1);
    alpha_ = alpha;
    target_entropy_ = target_entropy;
    kl_coef_ = kl_coef;

    // pi_theta(. | s) and pi_theta(. | s') in one actor pass (policy_pair)
    actor_tape_ = StackTape();
    Tensor out = stack_forward(actor_, at::cat({actor_in, next_actor_in}), Tensor(), -1, actor_tape_);
    auto halves = out.chunk(2, -1);
    Tensor loc_all = halves[0];
    raw_scale_ = halves[1] + softplus_bias;  // NormalParamExtractor: biased softplus, then the lower bound
    Tensor mapped = at::softplus(raw_scale_) + softplus_min;
    scale_lb_ = scale_lb;
    mapped_ = mapped;
    Tensor scale_all = mapped.clamp_min(scale_lb);
    loc_ = loc_all.narrow(0, 0, rows_);
    scale_ = scale_all.narrow(0, 0, rows_);

    // the TD(0) target (no gradient), drawn first as in SACLoss.forward
    Draw next = tanh_normal_draw(loc_all.narrow(0, rows_, rows_), scale_all.narrow(0, rows_, rows_));
    Tensor next_q = plain_forward(target, with_action(next_critic_state, next.action, action_col)).squeeze(-1);
    Tensor next_value = std::get<0>((next_q - alpha * next.log_prob).min(0));
    Tensor target_value = reward + gamma * not_terminated * next_value;

    // a~ ~ pi_theta(. | s), then the critics over (s, a) and (s, a~) in one stack
    draw_ = tanh_normal_draw(loc_, scale_);
    critic_tape_ = StackTape();
    Tensor q = stack_forward(critic_, with_action(critic_state, action, action_col), draw_.action, action_col,
                             critic_tape_).squeeze(-1);
    Tensor pred = q.narrow(1, 0, rows_);
    Tensor new_q = q.narrow(1, rows_, rows_);
    // torchrl.objectives.utils.distance_loss: 0 "l2", 1 "smooth_l1", 2 "l1"
    loss_function_ = loss_function;
    pred_ = pred;
    expanded_target_ = target_value.expand_as(pred);
    Tensor distance = loss_function == 0 ? at::mse_loss(pred, expanded_target_, at::Reduction::None)
                      : loss_function == 1 ? at::smooth_l1_loss(pred, expanded_target_, at::Reduction::None, 1.0)
                                           : at::l1_loss(pred, expanded_target_, at::Reduction::None);
    Tensor loss_qvalue = distance.sum(0).mean();
    Tensor td_error = std::get<0>((pred - target_value).abs().max(0));
    auto [min_q, argmin] = new_q.min(0);
    argmin_ = argmin;
    Tensor loss_actor = (alpha * draw_.log_prob - min_q).mean();
    Tensor log_prob = draw_.log_prob;
    Tensor loss_alpha = (-log_alpha * (log_prob + target_entropy)).mean();

    // the KL pull towards the coach policy on marked rows (policy_kl.PolicyKLLoss.terms, mean reduction)
    Tensor loss_kl = at::zeros({}, actor_in.options());
    Tensor kl_mean = at::zeros({}, actor_in.options());
    coach_ = coach_loc.has_value();
    if (coach_) {
      TORCH_CHECK(coach_scale.has_value() && coach_mask.has_value(), "native SAC: the coach's scale and mask");
      coach_loc_ = *coach_loc;
      coach_scale_ = *coach_scale;
      const Tensor& mask = *coach_mask;
      Tensor var_ratio = (scale_ / coach_scale_).pow(2);
      Tensor kl = 0.5 * (var_ratio + ((loc_ - coach_loc_) / coach_scale_).pow(2) - 1.0 - var_ratio.log()).sum(-1);
      Tensor marked = mask.sum();
      kl_weight_ = mask / marked;  // d kl_mean / d kl per row
      kl_mean = (kl * mask).sum() / marked;
      loss_kl = kl_coef * kl_mean;
    }
    return {loss_actor, loss_qvalue, loss_alpha, loss_kl, kl_mean, td_error, log_prob};
  }

  // Gradients given the incoming gradients of loss_actor, loss_qvalue, loss_alpha and loss_coach_kl (0-dim, or
  // None where a term does not reach the objective): the actor's parameters (4 per layer, undefined where a layer
  // has no norm), the critics' (the same) and log alpha's; a group no term reaches gets undefined gradients, as
  // autograd leaves them None (the actor from loss_actor and loss_coach_kl, the critics from loss_qvalue, log
  // alpha from loss_alpha).
  std::vector<Tensor> backward(const std::optional<Tensor>& g_actor, const std::optional<Tensor>& g_qvalue,
                               const std::optional<Tensor>& g_alpha, const std::optional<Tensor>& g_kl) {
    at::NoGradGuard no_grad;  // (below-autograd dispatch would hide the backward's products from Python modes)
    const double inv_rows = 1.0 / static_cast<double>(rows_);
    const bool actor_term = g_actor.has_value(), kl_term = coach_ && g_kl.has_value();
    std::vector<Tensor> actor_grads(4 * actor_.size()), critic_grads(4 * critic_.size());

    if (actor_term || g_qvalue.has_value()) {
      // the critics: the TD term on the (s, a) rows, the actor term through min_i Q_i(s, a~) on the (s, a~) rows
      Tensor d_pred = g_qvalue.has_value() ? distance_backward((*g_qvalue / static_cast<double>(rows_)).expand_as(pred_))
                                           : at::zeros_like(pred_);
      Tensor d_new = at::zeros_like(d_pred);
      if (actor_term) d_new.scatter_(0, argmin_.unsqueeze(0), (-inv_rows * *g_actor).expand({1, rows_}));
      Tensor q_grad = at::cat({d_pred, d_new}, 1).unsqueeze(-1);
      Tensor d_action;
      std::vector<Tensor> grads =
          stack_backward(critic_, critic_tape_, q_grad, rows_, action_col_, action_width_, true, &d_action);
      if (g_qvalue.has_value()) critic_grads = std::move(grads);
      if (actor_term || kl_term) actor_grads = actor_backward(actor_term ? *g_actor : Tensor(), d_action, g_kl);
    } else if (kl_term) {
      actor_grads = actor_backward(Tensor(), Tensor(), g_kl);
    }

    // the temperature: loss_alpha = mean(-log alpha (log pi + target entropy))
    Tensor d_log_alpha;
    if (g_alpha.has_value()) d_log_alpha = -((inv_rows * *g_alpha) * (draw_.log_prob + target_entropy_)).sum();

    std::vector<Tensor> grads = std::move(actor_grads);
    grads.insert(grads.end(), critic_grads.begin(), critic_grads.end());
    grads.push_back(d_log_alpha);
    actor_tape_ = StackTape();
    critic_tape_ = StackTape();
    return grads;
  }

 private:
  // d distance / d pred times grad (grad [N, B]), as autograd's backward of distance_loss's function.
  Tensor distance_backward(const Tensor& grad) const {
    if (loss_function_ == 0) return at::mse_loss_backward(grad, pred_, expanded_target_, at::Reduction::None);
    if (loss_function_ == 1)
      return at::smooth_l1_loss_backward(grad, pred_, expanded_target_, at::Reduction::None, 1.0);
    return grad * (pred_ - expanded_target_).sgn();  // l1_loss is (pred - target).abs(): abs's backward
  }

  // The actor's gradients from the actor term (g_actor, with d_action = d loss / d a~ through the critics) and the
  // KL term (g_kl), either possibly undefined.
  std::vector<Tensor> actor_backward(const Tensor& g_actor, const Tensor& d_action, const std::optional<Tensor>& g_kl) {
    const double inv_rows = 1.0 / static_cast<double>(rows_);
    Tensor d_loc = at::zeros_like(loc_), d_scale = at::zeros_like(scale_);
    if (g_actor.defined()) {
      // a~ = safe tanh(u), u = loc + eps scale; log pi = sum N(u; loc, scale) - sum log-Jacobian
      Tensor d_logp = (inv_rows * g_actor * alpha_).expand({rows_}).unsqueeze(-1);
      const Tensor& u = draw_.preimage;
      Tensor diff = u - loc_;
      Tensor var = scale_.pow(2);
      Tensor d_u = d_action * (1 - draw_.action.pow(2)) + d_logp * (-diff / var) +
                   d_logp * (2.0 - 4.0 * at::sigmoid(-2.0 * u));
      d_loc = d_u + d_logp * (diff / var);
      d_scale = d_u * draw_.eps + d_logp * (diff.pow(2) / (var * scale_) - 1.0 / scale_);
    }
    if (coach_ && g_kl.has_value()) {
      Tensor row = (kl_coef_ * *g_kl * kl_weight_).unsqueeze(-1);
      Tensor coach_var = coach_scale_.pow(2);
      d_loc = d_loc + row * ((loc_ - coach_loc_) / coach_var);
      d_scale = d_scale + row * (scale_ / coach_var - 1.0 / scale_);
    }
    // NormalParamExtractor: clamp_min (gradient where not clamped), then the softplus's derivative
    Tensor d_mapped = d_scale * (mapped_.narrow(0, 0, rows_) >= scale_lb_);
    Tensor d_raw = at::softplus_backward(d_mapped, raw_scale_.narrow(0, 0, rows_), 1.0, 20.0);
    return stack_backward(actor_, actor_tape_, at::cat({d_loc, d_raw}, -1), rows_, -1, 0, false, nullptr);
  }

  Layers actor_, critic_;
  StackTape actor_tape_, critic_tape_;
  Draw draw_;
  Tensor loc_, scale_, raw_scale_, mapped_, pred_, expanded_target_, argmin_, alpha_;
  Tensor coach_loc_, coach_scale_, kl_weight_;
  int64_t rows_ = 0, action_col_ = 0, action_width_ = 0, loss_function_ = 0;
  double target_entropy_ = 0, kl_coef_ = 0, scale_lb_ = 0;
  bool coach_ = false;
};

}  // namespace

PYBIND11_MODULE(TORCH_EXTENSION_NAME, m) {
  pybind11::class_<SacStep>(m, "SacStep")
      .def(pybind11::init<>())
      .def("forward", &SacStep::forward)
      .def("backward", &SacStep::backward);
}
