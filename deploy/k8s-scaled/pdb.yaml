# pdb.yaml - at most one circlemapd replica away at a time for voluntary
# disruptions (node drains, cluster upgrades): its running jobs are handed
# back to the shared queue, and two replicas keep taking jobs.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: circlemapd
  labels:
    app.kubernetes.io/name: circlemapd
spec:
  minAvailable: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: circlemapd
