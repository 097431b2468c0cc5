// The BehaviorTree.CPP peer of benchmarks/tick_vs_btcpp.py (see docs/performance.md).
//
//   btcpp_tick TREE.xml PERCEPTS.bin THRESHOLD
//   btcpp_tick --version
//
// TREE.xml is the priority encoding of a synthetic task: ReactiveFallback over the SBMs,
// per SBM a ReactiveFallback over ReactiveSequence(Above slot=k, Act id=k), goal end first.
// PERCEPTS.bin holds the percept sets: int64 sets, int64 percepts, then sets x percepts
// float64 (x_k of set s at s * percepts + k). Commands on stdin, one answer line each:
//   check            the selected Act id (or -1) for every set, in order
//   time FIRST COUNT BUDGET
//                    cycle sets FIRST..FIRST+COUNT-1 for about BUDGET seconds: seconds per tick
//   trees M          build M copies of the tree (one per agent, up to M; see many)
//   many N FIRST COUNT BUDGET [one]
//                    N agents ticked one after another, agent k on tree k mod M and set
//                    FIRST + k mod COUNT, cycled for about BUDGET seconds: seconds per agent-tick
//                    ("one": every agent on the first tree, BT.CPP's cache-friendliest case)
//   quit
// Choices that favour BT.CPP: a condition reads its percept from a plain array (no
// blackboard lookup per tick), and its slot port is parsed once, on the first tick.
#include <behaviortree_cpp/bt_factory.h>

#include <chrono>
#include <cstdint>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

namespace
{

struct Shared
{
  const double* percepts = nullptr;  // the set being ticked
  double threshold = 0.5;
  long selected = -1;                // Act id of this tick, -1 if none ran
};

// PF_k: SUCCESS when x_k > threshold.
class Above : public BT::ConditionNode
{
public:
  Above(const std::string& name, const BT::NodeConfig& config, Shared* shared)
    : BT::ConditionNode(name, config), shared_(shared)
  {}

  static BT::PortsList providedPorts() { return { BT::InputPort<long>("slot") }; }

  BT::NodeStatus tick() override
  {
    if(slot_ < 0)
    {
      slot_ = getInput<long>("slot").value();
    }
    return shared_->percepts[slot_] > shared_->threshold ? BT::NodeStatus::SUCCESS :
                                                           BT::NodeStatus::FAILURE;
  }

private:
  Shared* shared_;
  long slot_ = -1;
};

// AP_k: records itself and keeps RUNNING, like a motor behaviour.
class Act : public BT::StatefulActionNode
{
public:
  Act(const std::string& name, const BT::NodeConfig& config, Shared* shared)
    : BT::StatefulActionNode(name, config), shared_(shared)
  {}

  static BT::PortsList providedPorts() { return { BT::InputPort<long>("id") }; }

  BT::NodeStatus onStart() override
  {
    if(id_ < 0)
    {
      id_ = getInput<long>("id").value();
    }
    shared_->selected = id_;
    return BT::NodeStatus::RUNNING;
  }

  BT::NodeStatus onRunning() override
  {
    shared_->selected = id_;
    return BT::NodeStatus::RUNNING;
  }

  void onHalted() override {}

private:
  Shared* shared_;
  long id_ = -1;
};

std::vector<double> readPercepts(const std::string& path, int64_t& sets, int64_t& width)
{
  std::ifstream in(path, std::ios::binary);
  in.read(reinterpret_cast<char*>(&sets), sizeof sets);
  in.read(reinterpret_cast<char*>(&width), sizeof width);
  if(!in || sets <= 0 || width <= 0)
  {
    throw std::runtime_error("bad percept file " + path);
  }
  std::vector<double> values(static_cast<size_t>(sets * width));
  in.read(reinterpret_cast<char*>(values.data()),
          static_cast<std::streamsize>(values.size() * sizeof(double)));
  if(!in)
  {
    throw std::runtime_error("short percept file " + path);
  }
  return values;
}

}  // namespace

int main(int argc, char** argv)
{
  if(argc == 2 && std::string(argv[1]) == "--version")
  {
    std::cout << BT::LibraryVersionString() << std::endl;
    return 0;
  }
  if(argc != 4)
  {
    std::cerr << "usage: btcpp_tick TREE.xml PERCEPTS.bin THRESHOLD\n";
    return 2;
  }
  try
  {
    Shared shared;
    shared.threshold = std::stod(argv[3]);
    int64_t sets = 0;
    int64_t width = 0;
    const std::vector<double> percepts = readPercepts(argv[2], sets, width);

    BT::BehaviorTreeFactory factory;
    factory.registerNodeType<Above>("Above", &shared);
    factory.registerNodeType<Act>("Act", &shared);
    BT::Tree tree = factory.createTreeFromFile(argv[1]);
    BT::TreeNode* root = tree.rootNode();
    std::vector<BT::Tree> agents;  // the trees of "many" (benchmarks/many_agents.py)

    auto tick = [&](int64_t set) {
      shared.percepts = percepts.data() + set * width;
      shared.selected = -1;
      root->executeTick();
      return shared.selected;
    };

    std::string line;
    while(std::getline(std::cin, line))
    {
      std::istringstream cmd(line);
      std::string what;
      cmd >> what;
      if(what == "check")
      {
        for(int64_t s = 0; s < sets; s++)
        {
          std::cout << (s ? " " : "") << tick(s);
        }
        std::cout << std::endl;
      }
      else if(what == "time")
      {
        int64_t first = 0;
        int64_t count = 0;
        double budget = 0.0;
        cmd >> first >> count >> budget;
        using clock = std::chrono::steady_clock;
        const auto start = clock::now();
        int64_t n = 0;
        int64_t i = 0;
        double elapsed = 0.0;
        do
        {
          for(int k = 0; k < 10; k++)
          {
            tick(first + i);
            i = (i + 1) % count;
          }
          n += 10;
          elapsed = std::chrono::duration<double>(clock::now() - start).count();
        } while(elapsed < budget);
        std::cout.precision(17);
        std::cout << elapsed / static_cast<double>(n) << std::endl;
      }
      else if(what == "trees")
      {
        int64_t m = 0;
        cmd >> m;
        agents.clear();
        for(int64_t k = 0; k < m; k++)
        {
          agents.push_back(factory.createTreeFromFile(argv[1]));
        }
        std::cout << agents.size() << std::endl;
      }
      else if(what == "many")
      {
        int64_t agentsN = 0;
        int64_t first = 0;
        int64_t count = 0;
        double budget = 0.0;
        std::string one;
        cmd >> agentsN >> first >> count >> budget >> one;
        std::vector<BT::TreeNode*> roots;
        for(auto& t : agents)
        {
          roots.push_back(t.rootNode());
        }
        if(one == "one" || roots.empty())
        {
          roots.assign(1, root);
        }
        const int64_t m = static_cast<int64_t>(roots.size());
        using clock = std::chrono::steady_clock;
        const auto start = clock::now();
        int64_t n = 0;
        int64_t k = 0;
        double elapsed = 0.0;
        do
        {
          for(int j = 0; j < 10; j++)
          {
            shared.percepts = percepts.data() + (first + k % count) * width;
            roots[static_cast<size_t>(k % m)]->executeTick();
            k = (k + 1) % agentsN;
          }
          n += 10;
          elapsed = std::chrono::duration<double>(clock::now() - start).count();
        } while(elapsed < budget);
        std::cout.precision(17);
        std::cout << elapsed / static_cast<double>(n) << std::endl;
      }
      else if(what == "quit")
      {
        break;
      }
      else
      {
        std::cerr << "unknown command: " << line << "\n";
        return 2;
      }
    }
  }
  catch(const std::exception& ex)
  {
    std::cerr << "btcpp_tick: " << ex.what() << "\n";
    return 1;
  }
  return 0;
}
