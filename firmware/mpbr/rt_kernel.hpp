#pragma once
// The Mobile-PBR PE ray-tracing kernel (JSSC 2025 Sec. II-III, Fig. 5, 8, 19): what a PE does
// for each ray task GRTS hands it, in the PE's fixed-point width (BBIE/TIE through the PCU
// model, firmware/mpbr/intersect.hpp). RtProgram is the kernel as the array runs it: GRTS's
// task queue (models/mpbr/task_source.hpp). A task runs when a PE takes it, against that PE's
// OBJMEM (a segment still resident from an earlier task is not reloaded), and its cost is the
// phases it issued (models/mpbr/workload.hpp) while it ran; the rays it spawns join the queue
// when its completion reaches GRTS, so a child never starts before its parent. Costs therefore
// depend on the schedule (which PE ran what before), as on the chip.
//
// A frame (docs/mpbr.md, "Ray tracing on the array"):
//   - one primary task per pixel of the object's screen box (FOV-focused construction: every
//     other pixel takes the background straight from the maps, in O(1), and needs no task):
//     camera ray generation; the pixel's own depth-map entry through PPCD/UAC bounds the ray
//     (the background hit in O(1)); BBIE down the BBOX layers, EBBOX skips, segment loads and
//     TIE in the leaf TBBOXes; on a hit, shading (ambient, diffuse, specular) with the lights of
//     the 3-D lighting map;
//   - further tasks: a shadow ray per light for every object hit (object onto itself), a
//     reflection ray and a refraction ray where the material has them (recursively, to
//     max_depth), and a shadow task per light for every background pixel of the shadow region
//     (object onto background);
//   - secondary rays that leave the object meet the background through a screen-space march
//     over the clustered depth map (each step a PAMEM read through PPCD/UAC);
//   - every task ends with one write (its result) through GMAC.
// Dependencies: a primary task's shadow and secondary rays are its children; a primary that
// misses the object inside the shadow region spawns that pixel's background-shadow tasks; a
// pixel's composite follows the last of its background-shadow tasks. Results are combined in
// a fixed order (the kernel's own, not the schedule's), so the image does not depend on the
// schedule: a parent shades every light when it runs, and the shadow ray's answer decides
// whether the light's terms count.
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "firmware/mpbr/bbox_partition.hpp"
#include "firmware/mpbr/intersect.hpp"
#include "firmware/mpbr/ray_record.hpp"
#include "models/mpbr/pcu.hpp"
#include "models/mpbr/ppcd_uac.hpp"
#include "models/mpbr/task_source.hpp"
#include "models/mpbr/workload.hpp"
#include "scenes/image.hpp"
#include "scenes/mpbr/background.hpp"
#include "scenes/mpbr/background_processing.hpp"
#include "scenes/mpbr/mesh.hpp"
#include "scenes/mpbr/placement.hpp"

namespace rtlm::mpbr {

// How a segment (one OBJMEM load) reaches the PE when a ray enters its leaf TBBOX.
enum class SegmentLoad : std::uint8_t {
  Chain,     // every leaf visit loads [materials][TBBOX chain][triangles] (the 5.1 % reading)
  Free,      // segments are resident: no load cost (the "once" reading, 1.5 %)
  Resident,  // a leaf visit loads its segment into the PE's OBJMEM unless it is still there
             // from an earlier visit (least recently used segments leave first)
};
const char* to_string(SegmentLoad s);

// What a PE does without BBOX partitioning (docs/mpbr-rt.md): after the object's own box,
enum class Unpartitioned : std::uint8_t {
  Flat,      // every triangle, streamed through OBJMEM in file order
  Segments,  // the OBJMEM-sized chunks the file order gives, each behind its own box (one layer,
             // no spatial split): a chunk whose box the ray misses is skipped
  Leaves,    // the partitioner's leaves, each behind its box, without the layers above them (a
             // spatial split but no hierarchy)
};
const char* to_string(Unpartitioned u);

struct RtKernelParams {
  int max_depth = 4;       // reflection/refraction generations after the primary ray
  int max_lights = 4;      // brightest lights of the 3-D lighting map used for shading
  bool shadows = true;     // shadow rays from object hits (object onto itself)
  bool background_shadows = true;  // shadow tasks on the background (object onto background)
  bool partitioning = true;  // false: every ray streams every segment and tests every triangle
  Unpartitioned unpartitioned = Unpartitioned::Leaves;  // when partitioning is false
  int unpartitioned_samples = 16;  // camera rays per axis over the object's box that measure it
  bool ebbox = true;         // EBBOX skips during traversal
  // A closest-hit ray skips the boxes that begin beyond its closest hit so far (nearest
  // child first). false: it tests every box along its whole extent and every triangle of
  // every leaf it enters (the same closest hit; shadow rays still stop at their first hit).
  bool early_exit = true;
  SegmentLoad segment_load = SegmentLoad::Resident;
  // Width (bits) of the MAC, adder and compares the PCU charges for the parts computed in
  // double on the host: ray setup (camera rays, secondary directions, background-shadow
  // origins), shading, and the march. Division and square root stay on the 64-bit divider and
  // square-root unit (the PE's width). 0: the PE's width (mpbr.pe.width). Costs only: the
  // arithmetic is the same.
  // Default 32 (docs/mpbr-rt.md, reading 9): the paper enables 64 bits "during the object
  // intersection evaluation stage"; the divider and square root stay 64-bit.
  int setup_bits = 32, shade_bits = 32, march_bits = 32;
  int load_bytes_per_cycle = 8;  // OBJMEM fill bandwidth (assumed: a 64-bit port)
  std::int64_t near_threshold_lsb = kNearThresholdLsb;
  double ambient = 0.5;       // ambient = this x the mean shading of the unlit background
  int march_stride_px = 4;    // screen-space march step
  int march_max_steps = 256;
  int march_refine = 5;       // bisection steps after a crossing
  double march_thickness = 0.03;  // relative: a crossing within this share of the map depth hits
  double occlusion_slack = 0.1;   // a primary ray searches the object up to (1 + this) x the depth
  double shadow_margin = 0.5;  // background shadow region: at most this x the object box's
                               // size beyond each side of the box (assumed cap)
  double secondary_tmin = 1e-4;  // fraction of the mesh's diagonal: secondary rays start past it
  std::uint32_t banks = 8;       // PAMEM / frame-buffer banks the requests map onto
  int bank_word_bytes = 4;       // interleave: consecutive 32-bit words in consecutive banks
};

// The task kinds of a frame; each task carries its kind as its accounting class
// (RayTask::account), so the array reports busy and wait cycles by kind.
enum class TaskKind : std::uint8_t {
  Primary,
  Shadow,            // from an object hit toward a light (object onto itself)
  Reflection,
  Refraction,
  BackgroundShadow,  // from a background pixel of the shadow region toward a light
  Composite,         // a shadowed background pixel's lighting update
};
inline constexpr std::size_t kTaskKinds = 6;
static_assert(kTaskKinds <= kAccounts);
// primary, shadow, reflection, refraction, background_shadow, composite
const char* to_string(TaskKind k);

// What a compute cycle of the kernel goes to: finer than the evaluator stage it runs on (Stage),
// for the cycle budget (firmware/mpbr/pe_cycles.hpp, docs/mpbr-budget.md). Bookkeeping only.
enum class CostItem : std::uint8_t {
  RaySetup,      // camera rays, secondary directions, prepare_ray, a background-shadow ray's origin
  Bbie,          // box tests (TBBOX, EBBOX)
  Traversal,     // stack pops, EBBOX cover and child-order comparisons
  Tie,           // triangle tests
  SegmentLoad,   // a leaf's segment filled into OBJMEM
  PamemAddress,  // PPCD/UAC address of a map read
  Shading,       // hit setup, light terms, specular, compositing
  March,         // the screen-space march over the depth map
};
inline constexpr std::size_t kCostItems = 8;
const char* to_string(CostItem c);
// The memory requests a task issues.
enum class Request : std::uint8_t { PamemRead, SegmentRead, Write };
inline constexpr std::size_t kRequests = 3;
const char* to_string(Request r);

// One task kind's share of a frame: compute cycles by item and requests by type. Schedule-free
// (the waits are the array's: ArrayResult::account_*_wait).
struct KindLedger {
  std::array<std::uint64_t, kCostItems> compute{};
  std::array<std::uint64_t, kRequests> requests{};
  std::uint64_t compute_cycles() const;
  std::uint64_t request_count() const;
};

// What the host prepares once per scene.
struct RtScene {
  scenes::mpbr::BackgroundMaps maps;      // the exact maps (golden, composite)
  scenes::Image camera_image;             // display values: the background the object goes into
  scenes::mpbr::ProcessedBackground processed;  // lights + clustered maps in PAMEM
  scenes::mpbr::Mesh mesh;                // placed: camera frame
  Partition partition;
  PartitionParams partition_params;  // the record sizes the partition was made with
};

// Assembles a scene: processes the background (lights, clustered PAMEM image), places the object
// on `floor` (placement.hpp) and partitions it. `placement` (optional) gets the placement.
// tlm::ConfigError when the clustered maps do not fit `proc.pamem_bytes`; the callees' errors
// otherwise.
RtScene make_rt_scene(scenes::mpbr::BackgroundMaps maps, scenes::Image camera_image,
                      const scenes::mpbr::Plane& floor, const scenes::mpbr::Mesh& object,
                      const scenes::mpbr::PlacementParams& place,
                      const scenes::mpbr::ProcessingParams& proc, PartitionParams part,
                      scenes::mpbr::Placement* placement = nullptr);

struct RtFrameStats {
  std::uint64_t primary_tasks = 0, shadow_tasks = 0, background_shadow_tasks = 0,
                reflection_tasks = 0, refraction_tasks = 0;
  std::uint64_t composite_tasks = 0;  // background pixels a shadow darkens: one composite each
  std::uint64_t object_pixels = 0;  // primary rays that hit the object
  std::uint64_t bbie = 0, tie = 0, segment_loads = 0, ebbox_skips = 0;
  std::uint64_t segment_hits = 0;  // leaf visits whose segment was still in the PE's OBJMEM
  std::uint64_t pamem_reads = 0, writes = 0;
  std::uint64_t march_steps = 0;
  std::uint64_t bg_hit = 0, bg_left_view = 0, bg_behind = 0;  // secondary rays on the background
  std::uint64_t shadowed_background_pixels = 0;
  std::uint64_t saturated_ops = 0;
  // Cycles by evaluator stage (Bbox: ray setup + BBIE; Triangle: segment loads + TIE; Shade:
  // shading, background reads and march).
  std::uint64_t bbox_cycles = 0, triangle_cycles = 0, shade_cycles = 0;
  std::array<KindLedger, kTaskKinds> ledger{};  // by TaskKind
  int screen_x0 = 0, screen_y0 = 0, screen_x1 = 0, screen_y1 = 0;  // object box, inclusive
  int shadow_x0 = 0, shadow_y0 = 0, shadow_x1 = -1, shadow_y1 = -1;
};
nlohmann::json to_json(const RtFrameStats& s);

struct RtFrame {
  Workload workload;                     // render(): the tasks in the order they ran
  scenes::Image image;                   // display values
  std::vector<RayRecord> rays;           // when recording
  std::vector<BackgroundRayRecord> background_rays;
  RtFrameStats stats;
};

class RtKernel {
 public:
  // `pcu` is the PE's PCU configuration (its width sets the intersection format). Throws
  // std::invalid_argument for bad parameters, std::out_of_range when the scene does not fit the
  // fixed-point frame.
  RtKernel(const RtScene& scene, const RtKernelParams& p, const PcuParams& pcu,
           const PpcdParams& ppcd);
  RtKernel(const RtKernel&) = delete;
  RtKernel& operator=(const RtKernel&) = delete;
  ~RtKernel();

  // Renders the frame on one PE taking every task in queue order (a host-side reference: the
  // image is the array's, the costs are one PE's): the image, the workload, and (when
  // `record`) every ray for the goldens.
  RtFrame render(bool record) const;

  const CoordFrame& frame() const { return frame_; }
  // The cost of a traversal without partitioning once the object's box is hit (measured at
  // setup, docs/mpbr-rt.md), and the TIE calls and segment loads it stands for.
  std::uint64_t flat_traversal_cycles() const { return flat_cycles_ + flat_loads_; }
  std::uint64_t flat_traversal_ties() const { return flat_ties_; }
  std::uint64_t flat_traversal_loads() const { return flat_load_count_; }
  const std::vector<scenes::mpbr::Light3D>& lights() const { return lights_; }

 private:
  struct Impl;
  friend struct Impl;
  friend class RtProgram;
  void measure_unpartitioned(const PcuParams& intersection_params);
  const RtScene& scene_;
  RtKernelParams p_;
  PcuParams pcu_;
  PpcdParams ppcd_;
  CoordFrame frame_;
  std::vector<FixedTriangle> tris_;   // by mesh triangle id
  std::vector<FixedBox> boxes_;       // by partition node id
  std::vector<glm::dvec3> vnormal_;   // smooth vertex normals
  std::vector<scenes::mpbr::Light3D> lights_;
  double diag_ = 1;
  glm::dvec3 ambient_s_{0.0};  // ambient shading (linear)
  glm::dvec3 environment_{0.0};  // mean background radiance: what a ray leaving the view sees
  std::vector<glm::dvec3> bg_linear_;  // camera image, linear
  int shadow_x0_ = 0, shadow_y0_ = 0, shadow_x1_ = -1, shadow_y1_ = -1;
  int box_x0_ = 0, box_y0_ = 0, box_x1_ = -1, box_y1_ = -1;
  std::uint64_t flat_cycles_ = 0;
  std::uint64_t flat_bbie_cycles_ = 0;  // the box tests among flat_cycles_ (the rest is TIE)
  std::uint64_t flat_loads_ = 0;
  std::uint64_t flat_ties_ = 0, flat_load_count_ = 0;
};

// One PE's OBJMEM between tasks: the segments resident (least recently used first) and their
// bytes. The array's persist across frames: the chip keeps what it loaded.
struct PeObjmem {
  std::vector<std::pair<std::int32_t, std::int64_t>> resident;
  std::int64_t used = 0;
};
using ArrayObjmem = std::vector<PeObjmem>;

// One frame of the RT kernel as GRTS's task queue: the array's PEs take tasks from it
// (ArraySim::run, lt_schedule, functional_schedule); finish() then gives the frame.
class RtProgram final : public TaskSource {
 public:
  // `objmem`: the PEs' OBJMEMs (grown to the PEs that take tasks); both must outlive it.
  RtProgram(const RtKernel& kernel, ArrayObjmem& objmem, bool record);
  ~RtProgram() override;
  RtProgram(const RtProgram&) = delete;
  RtProgram& operator=(const RtProgram&) = delete;

  const RayTask* take(std::uint32_t pe, std::uint64_t cycle) override;
  void release(std::uint32_t pe, std::uint64_t cycle) override;
  bool drained() const override;
  std::uint64_t taken() const override;
  // Tasks ready now.
  std::size_t ready() const;
  // The tasks each PE ran in order (kind, start cycle given to take), when recording: for the
  // dependency tests.
  struct Ran {
    std::uint64_t id;      // in take order
    std::int64_t parent;   // the task that spawned it, -1 for a root
    std::uint32_t pe;
    std::uint64_t cycle;   // take's cycle
    std::uint64_t released;  // release's cycle (kNever before)
    TaskKind kind;
  };
  const std::vector<Ran>& ran() const;
  // After the run (drained): the image, the stats and (when recording) the rays. Once.
  RtFrame finish();

 private:
  std::unique_ptr<RtKernel::Impl> im_;
  std::unique_ptr<RtFrame> frame_;
};

}  // namespace rtlm::mpbr
