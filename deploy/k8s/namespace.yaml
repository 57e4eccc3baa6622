# Every INUS workload runs in this namespace; the network policies admit broker and database clients from it only.
apiVersion: v1
kind: Namespace
metadata:
  name: inus
  labels:
    app.kubernetes.io/part-of: inus
    pod-security.kubernetes.io/enforce: restricted
