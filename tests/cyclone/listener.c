/* A third-party subscriber built with another vendor's DDS (Cyclone DDS, C API, types generated
 * by Cyclone's idlc from the project's IDL). It subscribes to every documented topic of a swarm,
 * checks each sample (ids match the topic, quaternions are unit, steps never go back), and prints
 * per-topic counts and one agent's true state at a chosen step for comparison with agents.csv.
 *
 *   bsw_cyclone_listener DOMAIN TIMEOUT_S LAST_STEP PROBE_ID PROBE_STEP ID[:leader] ...
 *
 * It exits when every agent's truth reached LAST_STEP (or at TIMEOUT_S), 0 if every topic
 * delivered samples and none was wrong. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dds/dds.h"
#include "bearingswarm.h"

#define MAX_TOPICS 64
#define BATCH 64

enum kind { K_STATE, K_MEAS, K_STATUS, K_TRUTH, K_REF, K_CMD, K_SUMMARY };

struct topic {
  char name[96];
  enum kind kind;
  unsigned id;
  dds_entity_t reader;
  long samples, bad;
  unsigned long long last_step;
};

static struct topic topics[MAX_TOPICS];
static int ntopics;

static int unit(const bearingswarm_v1_Quat* q) {
  const double n = sqrt(q->qw * q->qw + q->qx * q->qx + q->qy * q->qy + q->qz * q->qz);
  return fabs(n - 1.0) < 1e-9;
}

static void add(dds_entity_t participant, enum kind kind, unsigned id, const char* name,
                const dds_topic_descriptor_t* desc, int reliable) {
  struct topic* t = &topics[ntopics++];
  snprintf(t->name, sizeof t->name, "%s", name);
  t->kind = kind;
  t->id = id;
  dds_entity_t topic = dds_create_topic(participant, desc, name, NULL, NULL);
  if (topic < 0) {
    fprintf(stderr, "cannot create topic %s: %s\n", name, dds_strretcode(-topic));
    exit(3);
  }
  dds_qos_t* qos = dds_create_qos();
  if (reliable) {
    dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  } else {
    dds_qset_reliability(qos, DDS_RELIABILITY_BEST_EFFORT, 0);
  }
  /* Reliable readers are transient-local: one discovered late still gets the writers' history
   * (the simulated-clock profile keeps 4096 samples), so no step is missed. */
  if (reliable) dds_qset_durability(qos, DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 4096);
  t->reader = dds_create_reader(participant, topic, qos, NULL);
  dds_delete_qos(qos);
  if (t->reader < 0) {
    fprintf(stderr, "cannot create reader %s: %s\n", name, dds_strretcode(-t->reader));
    exit(3);
  }
}

int main(int argc, char** argv) {
  if (argc < 7) {
    fprintf(stderr, "usage: %s DOMAIN TIMEOUT_S LAST_STEP PROBE_ID PROBE_STEP ID[:leader] ...\n", argv[0]);
    return 2;
  }
  const dds_domainid_t domain = (dds_domainid_t)atoi(argv[1]);
  const double timeout_s = atof(argv[2]);
  const unsigned long long last_step = strtoull(argv[3], NULL, 10);
  const unsigned probe_id = (unsigned)atoi(argv[4]);
  const unsigned long long probe_step = strtoull(argv[5], NULL, 10);
  dds_entity_t participant = dds_create_participant(domain, NULL, NULL);
  if (participant < 0) {
    fprintf(stderr, "cannot create participant: %s\n", dds_strretcode(-participant));
    return 3;
  }
  char name[96];
  for (int a = 6; a < argc; ++a) {
    const unsigned id = (unsigned)atoi(argv[a]);
    const int leader = strstr(argv[a], ":leader") != NULL;
    snprintf(name, sizeof name, "bsw/v1/agent/%u/state", id);
    add(participant, K_STATE, id, name, &bearingswarm_v1_AgentState_desc, 1);
    snprintf(name, sizeof name, "bsw/v1/agent/%u/measurements", id);
    add(participant, K_MEAS, id, name, &bearingswarm_v1_Measurements_desc, 1);
    snprintf(name, sizeof name, "bsw/v1/agent/%u/status", id);
    add(participant, K_STATUS, id, name, &bearingswarm_v1_AgentStatus_desc, 0);
    snprintf(name, sizeof name, "bsw/v1/sim/agent/%u/truth", id);
    add(participant, K_TRUTH, id, name, &bearingswarm_v1_SimTruth_desc, 1);
    if (leader) {
      snprintf(name, sizeof name, "bsw/v1/leader/%u/reference", id);
      add(participant, K_REF, id, name, &bearingswarm_v1_LeaderReference_desc, 1);
    }
  }
  add(participant, K_CMD, 0, "bsw/v1/swarm/command", &bearingswarm_v1_SwarmCommand_desc, 1);
  add(participant, K_SUMMARY, 0, "bsw/v1/monitor/summary", &bearingswarm_v1_MonitorSummary_desc, 1);

  void* samples[BATCH];
  dds_sample_info_t infos[BATCH];
  memset(samples, 0, sizeof samples);
  int probe_printed = 0;
  const dds_time_t t0 = dds_time();
  for (;;) {
    int all_done = 1;
    for (int k = 0; k < ntopics; ++k) {
      struct topic* t = &topics[k];
      samples[0] = NULL;
      const int n = dds_take(t->reader, samples, infos, BATCH, BATCH);
      for (int s = 0; s < n; ++s) {
        if (!infos[s].valid_data) continue;
        const void* p = samples[s];
        unsigned id = t->id;
        unsigned long long step = t->last_step;
        int ok = 1;
        switch (t->kind) {
          case K_STATE: {
            const bearingswarm_v1_AgentState* m = p;
            id = m->agent_id, step = m->step, ok = unit(&m->attitude_WB);
            break;
          }
          case K_MEAS: {
            const bearingswarm_v1_Measurements* m = p;
            id = m->agent_id, step = m->step;
            for (uint32_t i = 0; i < m->items._length; ++i) {
              const bearingswarm_v1_NeighborMeasurement* x = &m->items._buffer[i];
              const double g = sqrt(x->bearing_B.x * x->bearing_B.x + x->bearing_B.y * x->bearing_B.y + x->bearing_B.z * x->bearing_B.z);
              if (x->valid && (fabs(g - 1.0) > 1e-9 || x->range_m <= 0.0 || !unit(&x->relative_attitude) || x->relative_attitude.qw < 0.0)) ok = 0;
            }
            if (m->items._length == 0) ok = 0;
            break;
          }
          case K_STATUS: {
            const bearingswarm_v1_AgentStatus* m = p;
            id = m->agent_id, step = m->step;
            break;
          }
          case K_TRUTH: {
            const bearingswarm_v1_SimTruth* m = p;
            id = m->agent_id, step = m->step, ok = unit(&m->attitude_WB);
            if (id == probe_id && step == probe_step && !probe_printed) {
              printf("probe %u %llu %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", id, step,
                     m->position_W.x, m->position_W.y, m->position_W.z, m->velocity_W.x, m->velocity_W.y, m->velocity_W.z,
                     m->attitude_WB.qw, m->attitude_WB.qx, m->attitude_WB.qy, m->attitude_WB.qz, m->omega_B.x, m->omega_B.y,
                     m->omega_B.z);
              probe_printed = 1;
            }
            break;
          }
          case K_REF: {
            const bearingswarm_v1_LeaderReference* m = p;
            id = m->leader_id, step = m->step, ok = unit(&m->attitude_WD) && m->scale > 0.0;
            break;
          }
          case K_CMD: {
            const bearingswarm_v1_SwarmCommand* m = p;
            step = t->last_step, ok = m->kind <= bearingswarm_v1_COMMAND_LAND;
            break;
          }
          case K_SUMMARY: {
            const bearingswarm_v1_MonitorSummary* m = p;
            step = m->step, ok = m->agents_alive <= m->agents_expected && m->max_bearing_error >= 0.0;
            break;
          }
        }
        if (t->id != 0 && id != t->id) ok = 0;
        if (step < t->last_step && t->kind != K_STATUS) ok = 0;
        t->last_step = step;
        t->samples++;
        if (!ok) t->bad++;
      }
      if (n > 0) dds_return_loan(t->reader, samples, n);
      if (t->kind == K_TRUTH && t->last_step < last_step) all_done = 0;
    }
    const double elapsed = (double)(dds_time() - t0) / 1e9;
    if (all_done || elapsed > timeout_s) break;
    dds_sleepfor(DDS_MSECS(1));
  }
  int status = 0;
  for (int k = 0; k < ntopics; ++k) {
    printf("topic %s samples %ld bad %ld\n", topics[k].name, topics[k].samples, topics[k].bad);
    if (topics[k].samples == 0 || topics[k].bad != 0) status = 1;
  }
  dds_delete(participant);
  return status;
}
