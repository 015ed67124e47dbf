# kubectl apply -k docker/k8s
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - deployment.yaml
  - service.yaml
  - hpa.yaml
  - pdb.yaml
# Pin the image your registry serves without editing deployment.yaml:
# images:
#   - name: uavplan
#     newName: registry.example.com/uavplan
#     newTag: 0.1.0
