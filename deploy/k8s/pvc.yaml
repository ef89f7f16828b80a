# pvc.yaml - the data directory of circlemapd (jobs, uploads and results).
#
# Mounted at /data by deployment.yaml. ReadWriteOnce: one node, one writer,
# which is what the local-directory job store supports. Results are deleted
# --result-ttl (default 24 h) after their job ends, so the size is about a
# day of uploads plus results; the default storage class is used unless you
# set storageClassName.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: circlemapd-data
  labels:
    app.kubernetes.io/name: circlemapd
    app.kubernetes.io/component: server
spec:
  accessModes:
    - ReadWriteOnce
  resources:
    requests:
      storage: 10Gi
