// The scanning cells' physics steps of one control tick on torch's intra-op threads (rus_coach/envs/cell_stepping.py).
//
// Each cell is its own mjModel and mjData; a tick advances each of the given cells by n physics steps with mj_step,
// exactly as a loop over the cells does (the cells share nothing, so the states are bit-identical at any thread
// count). The cells are split over torch's OpenMP team (at::parallel_for, with the GIL released): the threads that
// the quality network and the policy use in the same env step, so the physics adds no thread of its own that would
// compete with them for the cores (a separate pool measured slower than the loop: docs/performance.md).

#include <ATen/Parallel.h>
#include <mujoco/mujoco.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <exception>
#include <stdexcept>
#include <vector>

namespace py = pybind11;

namespace {

// models[i], datas[i]: the addresses of cell i's mjModel and mjData (kept alive by the caller).
void step_cells(const std::vector<uintptr_t>& models, const std::vector<uintptr_t>& datas, int nstep) {
  if (models.size() != datas.size()) throw std::invalid_argument("step_cells: one model per data");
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

PYBIND11_MODULE(TORCH_EXTENSION_NAME, m) { m.def("step_cells", &step_cells); }
