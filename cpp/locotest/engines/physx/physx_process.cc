// The PhysX pieces that are one per process, whichever adapter asks: the lock that builds and releases worlds,
// the guard on PhysX's pthread keys and the count of worlds alive, the scene factory over SAPIEN's process-wide
// configuration, and the contact sink that PhysX's simulation callback fills.
#include <pthread.h>

#include <stdexcept>

#include "locotest/engines/physx/physx_shared.h"

namespace locotest {
namespace physx_adapter {
namespace {

// Pairs of touching shapes live in pools of slabs (PxSceneDesc::contactPairSlabSize, PhysX's default 256 pairs a
// slab); a world of one character holds a few dozen pairs, and PhysX preallocates a whole slab of its pair
// records (about 0.4 MB) with the first pair. Slabs of this many pairs keep a small world small; a crowd in one
// world adds slabs as its pairs grow, as it did before. The slab size is memory only: it leaves every bit alone.
constexpr px::PxU32 kContactPairSlab = 32;

// SAPIEN's CPU system, whose scene is made again with SAPIEN's own settings, read back from the scene it made
// (SAPIEN's scene description sets no slab size), and the slab size above.
class SlimPhysxSystem final : public spx::PhysxSystemCpu {
 public:
  explicit SlimPhysxSystem(px::PxBroadPhaseType::Enum broad_phase) {
    px::PxScene* old = mPxScene;
    px::PxSceneDesc d(old->getPhysics().getTolerancesScale());
    d.gravity = old->getGravity();
    d.simulationEventCallback = old->getSimulationEventCallback();
    d.contactModifyCallback = old->getContactModifyCallback();
    d.ccdContactModifyCallback = old->getCCDContactModifyCallback();
    d.filterShaderData = old->getFilterShaderData();
    d.filterShaderDataSize = old->getFilterShaderDataSize();
    d.filterShader = old->getFilterShader();
    d.filterCallback = old->getFilterCallback();
    d.kineKineFilteringMode = old->getKinematicKinematicFilteringMode();
    d.staticKineFilteringMode = old->getStaticKinematicFilteringMode();
    d.broadPhaseType = broad_phase;
    d.limits = old->getLimits();
    d.frictionType = old->getFrictionType();
    d.solverType = old->getSolverType();
    d.bounceThresholdVelocity = old->getBounceThresholdVelocity();
    d.frictionOffsetThreshold = old->getFrictionOffsetThreshold();
    d.frictionCorrelationDistance = old->getFrictionCorrelationDistance();
    d.flags = old->getFlags();
    d.cpuDispatcher = old->getCpuDispatcher();
    d.cudaContextManager = old->getCudaContextManager();
    d.userData = old->userData;
    d.solverBatchSize = old->getSolverBatchSize();
    d.solverArticulationBatchSize = old->getSolverArticulationBatchSize();
    d.maxBiasCoefficient = old->getMaxBiasCoefficient();
    d.contactReportStreamBufferSize = old->getContactReportStreamBufferSize();
    d.ccdMaxPasses = old->getCCDMaxPasses();
    d.ccdThreshold = old->getCCDThreshold();
    d.ccdMaxSeparation = old->getCCDMaxSeparation();
    d.wakeCounterResetValue = old->getWakeCounterResetValue();
    d.gpuDynamicsConfig = old->getGpuDynamicsConfig();
    d.staticStructure = old->getStaticStructure();
    d.dynamicStructure = old->getDynamicStructure();
    d.dynamicTreeRebuildRateHint = old->getDynamicTreeRebuildRateHint();
    // the adapter asks no scene queries (raycasts, overlaps): their trees are not rebuilt after every step,
    // which grew a build stack on the heap each time (measured with gdb on PxArray::growAndPushBack)
    d.sceneQueryUpdateMode = px::PxSceneQueryUpdateMode::eBUILD_DISABLED_COMMIT_DISABLED;
    d.contactPairSlabSize = kContactPairSlab;
    if (old->getNbActors(px::PxActorTypeFlag::eRIGID_STATIC | px::PxActorTypeFlag::eRIGID_DYNAMIC) != 0 ||
        old->getNbArticulations() != 0 || old->getNbConstraints() != 0)
      throw std::logic_error("physx: SAPIEN's new scene is not empty");
    px::PxScene* made = old->getPhysics().createScene(d);
    if (!made) throw std::runtime_error("physx: PhysX could not create a scene");
    old->release();
    mPxScene = made;
  }
};

// PhysX worlds alive (LiveWorld), for check_thread_keys' message
std::atomic<int> g_live_worlds{0};

}  // namespace

std::mutex& build_mutex() {
  static std::mutex m;
  return m;
}

// Every PhysX 5.3 scene takes one of the process's thread-local keys (PxTlsAlloc, a pthread key; glibc has
// 1024 in all) and gives it back when released. When none is left PhysX does not notice: the scene keeps key 0
// and deletes it when released, which is another library's key (Python's own thread-state key: the next
// time the interpreter looked up a thread it ended the process, "Couldn't create autoTSSkey mapping", after
// 2,000 PhysX worlds). So a world is refused while fewer keys are free than making one takes (SAPIEN's scene
// and ours, for a moment both), with the count of PhysX worlds alive.
void check_thread_keys(const char* engine) {
  constexpr int kNeeded = 2, kSpare = 4;  // the two scenes of a build, and a few for other libraries
  pthread_key_t keys[kNeeded + kSpare];
  int made = 0;
  while (made < kNeeded + kSpare && pthread_key_create(&keys[made], nullptr) == 0) ++made;
  for (int i = 0; i < made; ++i) pthread_key_delete(keys[i]);
  if (made < kNeeded + kSpare)
    throw std::runtime_error(
        std::string(engine) + ": no thread-local key is left for another PhysX world (" +
        std::to_string(g_live_worlds.load()) + " PhysX worlds are alive; PhysX 5.3 holds one of the process's "
        "1024 pthread keys per scene). Release some worlds first, or put the characters into one engine world "
        "(World(..., shared_world=True)), which is one scene for all of them");
}

void LiveWorld::count() { counted = true, ++g_live_worlds; }
LiveWorld::~LiveWorld() {
  if (counted) --g_live_worlds;
}

std::shared_ptr<spx::PhysxSystemCpu> make_physx_system(const PhysxSettings& s) {
  spx::PhysxSceneConfig cfg;
  cfg.gravity = sp::Vec3(0.f, float(s.gravity), 0.f);
  cfg.bounceThreshold = float(s.bounce_threshold);
  cfg.enablePCM = s.pcm;
  cfg.enableTGS = s.solver == "tgs";
  cfg.enableCCD = false;
  cfg.enableEnhancedDeterminism = s.enhanced_determinism;
  cfg.enableFrictionEveryIteration = s.friction_every_iteration;
  cfg.cpuWorkers = uint32_t(s.cpu_workers);
  spx::PhysxDefault::setSceneConfig(cfg);
  return std::make_shared<SlimPhysxSystem>(s.broad_phase == "sap"   ? px::PxBroadPhaseType::eSAP
                                           : s.broad_phase == "abp" ? px::PxBroadPhaseType::eABP
                                                                    : px::PxBroadPhaseType::ePABP);
}

void ContactSink::onContact(const px::PxContactPairHeader& header, const px::PxContactPair* pairs, px::PxU32 n) {
  const Owner* side[2] = {find(header.actors[0]), find(header.actors[1])};
  if (!side[0] && !side[1]) return;
  // two characters of a shared world: PhysX resolves the contact; it is not reported (the contacts that the
  // controllers and the fall test read are the ground's and the terrain's, as on the other engines)
  if (side[0] && side[1]) return;
  for (px::PxU32 i = 0; i < n; ++i) {
    const px::PxContactPair& cp = pairs[i];
    if (cp.events & px::PxPairFlag::eNOTIFY_TOUCH_LOST) continue;
    const px::PxU32 k = cp.extractContacts(points_.data(), px::PxU32(points_.size()));
    for (px::PxU32 j = 0; j < k; ++j) {
      const px::PxContactPairPoint& p = points_[j];
      // a speculative point that pushed nothing is not a touch (ODE reports overlaps only)
      if (p.separation > 0 && p.impulse.isZero()) continue;
      // the impulse acts on the first shape's actor along the normal, which points the way it is pushed
      for (int s = 0; s < 2; ++s) {
        if (!side[s]) continue;
        const double sign = s == 0 ? 1.0 : -1.0;
        lists[size_t(side[s]->character)]->push_back(
            {side[s]->body, v3(p.position), v3(p.impulse) * (sign * inv_dt)});
      }
    }
  }
}

}  // namespace physx_adapter
}  // namespace locotest
