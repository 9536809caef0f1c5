// The URDF-to-SDFormat conversion of Gazebo (libsdformat), for tests/test_clients.py: it
// prints the links and masses of the converted model, its joint count, and the pose of each
// named link in another (at zero joint positions). Built by the test with g++.
#include <iostream>
#include <string>
#include <sdf/sdf.hh>
int main(int argc, char **argv) {
  if (argc < 2) return 2;
  sdf::Root root;
  sdf::Errors errors = root.Load(argv[1]);
  for (const auto &e : errors) std::cout << "error " << e.Message() << "\n";
  const sdf::Model *model = root.Model();
  if (!model) { std::cout << "nomodel\n"; return 1; }
  std::cout.precision(17);
  for (uint64_t i = 0; i < model->LinkCount(); ++i) {
    const sdf::Link *link = model->LinkByIndex(i);
    std::cout << "link " << link->Name() << " " << link->Inertial().MassMatrix().Mass() << "\n";
  }
  std::cout << "joints " << model->JointCount() << "\n";
  for (uint64_t i = 0; i < model->FrameCount(); ++i)
    std::cout << "frame " << model->FrameByIndex(i)->Name() << "\n";
  for (int k = 2; k + 1 < argc; k += 2) {  // pose of frame argv[k] in frame argv[k+1]
    ignition::math::Pose3d pose;
    std::string name = argv[k];
    sdf::Errors errs;
    if (const sdf::Link *l = model->LinkByName(name)) errs = l->SemanticPose().Resolve(pose, argv[k + 1]);
    else if (const sdf::Frame *f = model->FrameByName(name)) errs = f->SemanticPose().Resolve(pose, argv[k + 1]);
    else { std::cout << "noframe " << name << "\n"; continue; }
    for (const auto &e : errs) std::cout << "error " << e.Message() << "\n";
    auto p = pose.Pos(); auto q = pose.Rot();
    std::cout << "pose " << name << " " << p.X() << " " << p.Y() << " " << p.Z() << " "
              << q.W() << " " << q.X() << " " << q.Y() << " " << q.Z() << "\n";
  }
  return 0;
}
