// The scanning cells' control tick outside Python (rus_coach/envs/cell_stepping.py): the controller's readings of every
// cell in one call, the servo targets and physics steps of every cell in another, on torch's intra-op threads, and
// the forces measured at the end of the tick in a third.
//
// Each cell is its own mjModel and mjData; a tick advances each of the given cells by n physics steps with mj_step,
// exactly as a loop over the cells does (the cells share nothing, so the states are bit-identical at any thread
// count). The cells are split over torch's OpenMP team (at::parallel_for, with the GIL released): the threads that
// the quality network and the policy use in the same env step, so the physics adds no thread of its own that would
// compete with them for the cores (a separate pool measured slower than the loop: docs/performance.md).

#include <ATen/Parallel.h>
#include <mujoco/mujoco.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <exception>
#include <optional>
#include <string>
#include <stdexcept>
#include <vector>

namespace py = pybind11;

namespace {

using Array = py::array_t<double, py::array::c_style>;

void check_rows(const Array& a, size_t rows, std::vector<py::ssize_t> tail, const char* name) {
  if (a.ndim() != static_cast<py::ssize_t>(tail.size()) + 1 || static_cast<size_t>(a.shape(0)) < rows)
    throw std::invalid_argument(std::string("cell_stepping: ") + name + " has the wrong shape");
  for (size_t i = 0; i < tail.size(); ++i)
    if (a.shape(i + 1) != tail[i]) throw std::invalid_argument(std::string("cell_stepping: ") + name + " has the wrong shape");
}

// For cell i (models[i], datas[i]: the addresses of its mjModel and mjData, kept alive by the caller) what the control
// law reads, into row i of the outputs: the Jacobian [6, 7] of site `site` on the arm's 7 dofs from `dof_adr`
// (mj_jacSite, linear rows then angular), the arm's joint angles [7] from `qpos_adr`, the site's (x, y), and the
// rotation vector [3] taking the site's orientation to target_quat[i] (MuJoCo's quaternion arithmetic) -- the same
// calls and copies as ScannerPhysics.tip_jacobian, joint_pos_view, tip_position_view and tip_rotation_error.
void read_cells(const std::vector<uintptr_t>& models, const std::vector<uintptr_t>& datas, int site, int qpos_adr,
                int dof_adr, const Array& target_quat, Array& jac, Array& q, Array& tip_xy, Array& rotvec) {
  const size_t k = datas.size();
  if (models.size() != k) throw std::invalid_argument("read_cells: one model per data");
  check_rows(target_quat, k, {4}, "target_quat");
  check_rows(jac, k, {6, 7}, "jac");
  check_rows(q, k, {7}, "q");
  check_rows(tip_xy, k, {2}, "tip_xy");
  check_rows(rotvec, k, {3}, "rotvec");
  auto quat_in = target_quat.unchecked<2>();
  auto jac_out = jac.mutable_unchecked<3>();
  auto q_out = q.mutable_unchecked<2>();
  auto xy_out = tip_xy.mutable_unchecked<2>();
  auto rot_out = rotvec.mutable_unchecked<2>();
  std::vector<mjtNum> jacp, jacr;
  for (size_t i = 0; i < k; ++i) {
    const mjModel* m = reinterpret_cast<const mjModel*>(models[i]);
    const mjData* d = reinterpret_cast<const mjData*>(datas[i]);
    if (site < 0 || site >= m->nsite || dof_adr < 0 || dof_adr + 7 > m->nv || qpos_adr < 0 || qpos_adr + 7 > m->nq)
      throw std::out_of_range("read_cells: site, dof or qpos address outside the model");
    jacp.assign(3 * m->nv, 0.0);
    jacr.assign(3 * m->nv, 0.0);
    mj_jacSite(m, d, jacp.data(), jacr.data(), site);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 7; ++c) {
        jac_out(i, r, c) = jacp[r * m->nv + dof_adr + c];
        jac_out(i, 3 + r, c) = jacr[r * m->nv + dof_adr + c];
      }
    for (int c = 0; c < 7; ++c) q_out(i, c) = d->qpos[qpos_adr + c];
    xy_out(i, 0) = d->site_xpos[3 * site];
    xy_out(i, 1) = d->site_xpos[3 * site + 1];
    mjtNum quat[4], target[4], error[4], vel[3];
    mju_mat2Quat(quat, d->site_xmat + 9 * site);
    mju_negQuat(quat, quat);
    for (int c = 0; c < 4; ++c) target[c] = quat_in(i, c);
    mju_mulQuat(error, target, quat);
    mju_quat2Vel(vel, error, 1.0);
    for (int c = 0; c < 3; ++c) rot_out(i, c) = vel[c];
  }
}

// For cell i the normal force with which its probe presses on the phantom, into forces[i]: the tool's weight along z
// less the wrist sensor's force rotated into the phantom frame (the third row of site `ft_site`'s axes times the
// force sensor's three values from `force_adr`) -- ScannerPhysics.contact_force's arithmetic, in its order.
void read_forces(const std::vector<uintptr_t>& models, const std::vector<uintptr_t>& datas, int ft_site, int force_adr,
                 double tool_weight_z, Array& forces) {
  const size_t k = datas.size();
  if (models.size() != k) throw std::invalid_argument("read_forces: one model per data");
  check_rows(forces, k, {}, "forces");
  auto out = forces.mutable_unchecked<1>();
  for (size_t i = 0; i < k; ++i) {
    const mjModel* m = reinterpret_cast<const mjModel*>(models[i]);
    const mjData* d = reinterpret_cast<const mjData*>(datas[i]);
    if (ft_site < 0 || ft_site >= m->nsite || force_adr < 0 || force_adr + 3 > m->nsensordata)
      throw std::out_of_range("read_forces: site or sensor address outside the model");
    const mjtNum* z = d->site_xmat + 9 * ft_site + 6;
    const mjtNum* sensed = d->sensordata + force_adr;
    out(i) = tool_weight_z - (z[0] * sensed[0] + z[1] * sensed[1] + z[2] * sensed[2]);
  }
}

// Each cell's servo targets (ctrl, from row i of `ctrl`, nu values) where given, then `nstep` physics steps each.
void step_cells(const std::vector<uintptr_t>& models, const std::vector<uintptr_t>& datas, int nstep,
                const std::optional<Array>& ctrl) {
  if (models.size() != datas.size()) throw std::invalid_argument("step_cells: one model per data");
  if (ctrl.has_value() && !datas.empty()) {
    const size_t k = datas.size();
    const int nu = reinterpret_cast<const mjModel*>(models[0])->nu;
    check_rows(*ctrl, k, {nu}, "ctrl");
    auto in = ctrl->unchecked<2>();
    for (size_t i = 0; i < k; ++i) {
      if (reinterpret_cast<const mjModel*>(models[i])->nu != nu)
        throw std::invalid_argument("step_cells: the cells' models differ in their controls");
      mjData* d = reinterpret_cast<mjData*>(datas[i]);
      for (int c = 0; c < nu; ++c) d->ctrl[c] = in(i, c);
    }
  }
  std::vector<std::exception_ptr> errors(datas.size());
  {
    py::gil_scoped_release release;
    at::parallel_for(0, static_cast<int64_t>(datas.size()), 1, [&](int64_t begin, int64_t end) {
      for (int64_t i = begin; i < end; ++i) {
        try {
          const mjModel* m = reinterpret_cast<const mjModel*>(models[i]);
          mjData* d = reinterpret_cast<mjData*>(datas[i]);
          for (int s = 0; s < nstep; ++s) mj_step(m, d);
        } catch (...) {  // MuJoCo's error handler throws: hand it to the calling thread
          errors[i] = std::current_exception();
        }
      }
    });
  }
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
}

}  // namespace

PYBIND11_MODULE(TORCH_EXTENSION_NAME, m) {
  // the outputs are written in place: never converted (a copy would take the values)
  m.def("read_cells", &read_cells, py::arg("models"), py::arg("datas"), py::arg("site"), py::arg("qpos_adr"),
        py::arg("dof_adr"), py::arg("target_quat"), py::arg("jac").noconvert(), py::arg("q").noconvert(),
        py::arg("tip_xy").noconvert(), py::arg("rotvec").noconvert());
  m.def("read_forces", &read_forces, py::arg("models"), py::arg("datas"), py::arg("ft_site"), py::arg("force_adr"),
        py::arg("tool_weight_z"), py::arg("forces").noconvert());
  m.def("step_cells", &step_cells, py::arg("models"), py::arg("datas"), py::arg("nstep"), py::arg("ctrl") = py::none());
}
